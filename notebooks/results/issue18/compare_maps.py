"""Whether two sets of episode folders hold the same maps: bytes, then metrics.

    python notebooks/results/issue18/compare_maps.py BEFORE_DIR AFTER_DIR

Each DIR holds one ``explorer run`` folder per object (``box``, ``cylinder``, ...).
Prints one Markdown row per object: whether ``map.npz`` and ``trajectory.npz`` are
byte-identical, and the largest relative difference of the ground-truth metrics of
``episode.json`` (timings left out: they are the point of the change).
"""

from __future__ import annotations

import filecmp
import json
import sys
from pathlib import Path

TIMINGS = ("wall_time_s", "loop_wall_time_s", "real_time_factor", "planning_time",
           "physics_wall_time_s", "record_wall_time_s", "record_loop_time_s")


def main(before: Path, after: Path) -> None:
    """Print the table for the object folders of ``before`` against ``after``."""
    print("| object | map.npz | trajectory.npz | metrics compared | largest relative difference |")
    print("|---|---|---|---|---|")
    for a in sorted(p for p in before.iterdir() if (p / "map.npz").exists()):
        b = after / a.name
        same_map = filecmp.cmp(a / "map.npz", b / "map.npz", shallow=False)
        same_traj = filecmp.cmp(a / "trajectory.npz", b / "trajectory.npz", shallow=False)
        ma = json.loads((a / "episode.json").read_text())["metrics"]
        mb = json.loads((b / "episode.json").read_text())["metrics"]
        worst, n = 0.0, 0
        for key, va in ma.items():
            if any(key.startswith(t) for t in TIMINGS) or not isinstance(va, int | float):
                continue
            vb = mb.get(key)
            if not isinstance(vb, int | float):
                continue
            n += 1
            if va != vb:
                worst = max(worst, abs(vb - va) / max(abs(va), 1e-12))
        print(f"| {a.name} | {'identical' if same_map else 'differs'} | "
              f"{'identical' if same_traj else 'differs'} | {n} | {worst:.3g} |")


if __name__ == "__main__":
    main(Path(sys.argv[1]), Path(sys.argv[2]))
