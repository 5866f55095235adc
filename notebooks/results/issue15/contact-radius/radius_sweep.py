"""Re-read an episode's map under other contact radii: what would be Contact, and its figures.

For each radius [voxels] given, every contact set of ``map.npz`` whose voxels include one
within that radius of all the others has those voxels painted Contact (every other Contact
voxel becomes PossibleContact), and the map's metrics are recomputed against the true
object of ``episode.json`` (ground truth: for evaluation only, as the metrics are). The
Empty voxels are the episode's: this changes only what is called Contact.

Run: .venv/bin/python notebooks/results/issue15/contact-radius/radius_sweep.py EPISODE_DIR 1.5 3 6
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from explorer.evaluation.metrics import map_metrics
from explorer.evaluation.solids import placed_solid
from explorer.io.map_io import load_map, sets_from_arrays
from explorer.map.voxel_map import State
from explorer.sweeping.contact_sets import eccentricities


def main(folder: str, radii: list[float]) -> None:
    """Print the table: the map re-read under each radius."""
    d = Path(folder)
    vmap, a = load_map(d / "map.npz")
    obj = placed_solid(json.loads((d / "episode.json").read_text())["object"])
    if obj is None:
        raise SystemExit("the episode's object has no solid here (a URDF)")
    g = vmap.grid
    sets = []
    for s in sets_from_arrays(a):
        ijk = g.unlinear(np.asarray(s.voxels))
        sets.append((ijk, eccentricities(g.centers(ijk))))
    base = vmap.dense().copy()
    base[base == State.CONTACT] = State.POSSIBLE_CONTACT
    print("| radius [voxels] | sets localized | coverage_5mm | coverage | error p95 [mm] "
          "| error max [mm] |")
    print("|---|---|---|---|---|---|")
    for r in radii:
        st = base.copy()
        n = 0
        for ijk, ecc in sets:
            core = ecc <= r * g.resolution + 1e-9
            if core.any():
                n += 1
                q = ijk[core]
                st[q[:, 0], q[:, 1], q[:, 2]] = State.CONTACT
        vmap.set_states(np.argwhere(np.ones(st.shape, bool)), st.reshape(-1))
        m = map_metrics(vmap, obj)

        def f(v: float | None) -> str:
            return "null" if v is None else f"{v:.3f}"

        print(f"| {r:g} | {n} | {f(m['coverage_5mm'])} | {f(m['coverage'])} "
              f"| {f(m['contact_error_p95_mm'])} | {f(m['contact_error_max_mm'])} |")


if __name__ == "__main__":
    main(sys.argv[1], [float(v) for v in sys.argv[2:]] or [1.5])
