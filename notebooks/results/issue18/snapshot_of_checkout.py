"""A ``bench-history/1`` snapshot of a checkout that predates ``explorer bench all``.

Run with that checkout first on the path, from its top folder, e.g. for the commit
before issue 18 (641d93f)::

    git worktree add /tmp/before 641d93f
    cd /tmp/before && PYTHONPATH=. /path/to/.venv/bin/python \
        /path/to/notebooks/results/issue18/snapshot_of_checkout.py [--quick] > before.json

It calls that checkout's own benchmark functions with the parameters
``explorer bench all`` uses (``explorer/evaluation/history.py``), so that the two
snapshots compare like for like: the sweep bench's five passes (three in quick) are
five calls, each one pass, and their median; the rest as they are. The snapshot itself
(schema, commit, machine) is made by this repository's ``history.snapshot``, so that it has
the format ``explorer bench all`` writes.
"""

from __future__ import annotations

import importlib.util
import json
import sys
import time
from pathlib import Path

import numpy as np

#: This repository's ``explorer/evaluation/history.py``, whose snapshot format the
#: old checkout (first on the path, without that module) is written in.
HISTORY = Path(__file__).resolve().parents[3] / "explorer" / "evaluation" / "history.py"


def _history():
    """The history module of this repository, loaded from its file (not the checkout's)."""
    spec = importlib.util.spec_from_file_location("_bench_history", HISTORY)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def main() -> None:
    """Run the benchmarks of the checkout on the path and print its snapshot."""
    quick = "--quick" in sys.argv
    from explorer.evaluation import bench

    say = lambda m: print(f"snapshot: {m}", file=sys.stderr, flush=True)  # noqa: E731
    out = {}

    def timed(key, fn):
        say(key)
        t0 = time.perf_counter()
        out[key] = fn()
        out[key]["bench_wall_time_s"] = time.perf_counter() - t0

    def sweep():
        kw = (dict(updates=500, warmup=500, numpy_updates=20, octomap_updates=10) if quick
              else {})
        runs = [bench.bench_sweep(seed=0, **kw) for _ in range(3 if quick else 5)]
        res = dict(runs[len(runs) // 2])
        for key in ("us_per_link_update", "octomap_us_per_link_update",
                    "numpy_us_per_link_update"):
            res[key] = float(np.median([r[key] for r in runs]))
        res["us_per_link_update_runs"] = [r["us_per_link_update"] for r in runs]
        res["speedup_vs_octomap"] = res["octomap_us_per_link_update"] / res["us_per_link_update"]
        res["speedup_vs_numpy"] = res["numpy_us_per_link_update"] / res["us_per_link_update"]
        res["statistic"] = "median of one-pass calls"
        return res

    timed("sweep", sweep)
    if not quick:
        timed("memory", lambda: bench.bench_memory())
    from sim.bench import run_sim_benchmark

    timed("sim", lambda: run_sim_benchmark(seed=0))
    if not quick:
        from sim.quiet import stdout_to_stderr
        from sim.sinking import run_sinking_benchmark

        def sinking():
            with stdout_to_stderr():
                return run_sinking_benchmark()

        timed("sinking", sinking)
    budget = 10.0 if quick else 30.0
    timed("episode", lambda: bench.bench_episode(seed=0, budget=budget, strategy="planned"))
    timed("episode_scripted",
          lambda: bench.bench_episode(seed=0, budget=budget, strategy="scripted"))
    if not quick:
        timed("batch", lambda: bench.bench_batch(seed=0))
        from planners.bench import bench_planning

        timed("planning", lambda: bench_planning(planner="rrtstar", cost="path_length", seed=1))
    history = _history()
    print(json.dumps(history.snapshot(out, quick, commit=history.git_commit(Path.cwd())),
                     indent=1))


if __name__ == "__main__":
    main()
