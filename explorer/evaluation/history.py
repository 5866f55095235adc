"""A benchmark history: every ``explorer bench`` in one JSON, and its ratios to a baseline.

``explorer bench all`` runs each benchmark of :data:`SUITE` (or, with ``--quick``,
the short versions of :data:`QUICK`, which CI runs as a report) and writes one
snapshot (schema ``bench-history/1``): the commit it ran on (and whether the work
tree had changes), the machine, and each benchmark's own JSON. ``explorer bench
compare NEW.json`` prints, for each figure of :data:`FIGURES` that both snapshots
hold, the baseline, the new value and their ratio, with the direction that is
better; ``notebooks/results/bench/baseline.json`` is the committed baseline.

Figures are compared, never judged: a ratio is a report, not a test (timings on a
shared machine vary by tens of percent between runs).
"""

from __future__ import annotations

import datetime
import json
import os
import platform
import subprocess
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from explorer.exceptions import InvalidInputError

SCHEMA = "bench-history/1"
#: The committed baseline ``explorer bench compare`` reads by default.
BASELINE = Path(__file__).resolve().parents[2] / "notebooks" / "results" / "bench" / "baseline.json"

#: figure -> "lower" or "higher" (which is better), per benchmark key of a snapshot.
FIGURES: dict[str, dict[str, str]] = {
    "sweep": {"us_per_link_update": "lower", "speedup_vs_octomap": "higher",
              "speedup_vs_numpy": "higher"},
    "memory": {"map_bytes": "lower", "ratio_to_octomap": "lower", "sweep_s": "lower"},
    "sim": {"real_time_factor": "higher", "physics_ceiling_rtf": "higher"},
    "episode": {"real_time_factor": "higher", "loop_wall_time_s": "lower",
                "planning_time_p50_s": "lower", "own_work_s_per_sim_s": "lower",
                "physics_ceiling_rtf": "higher"},
    "episode_scripted": {"real_time_factor": "higher", "loop_wall_time_s": "lower",
                         "own_work_s_per_sim_s": "lower", "physics_ceiling_rtf": "higher"},
    "batch": {"episodes_per_hour_1": "higher", "episodes_per_hour_2": "higher"},
    "planning": {"planning_time_p50_s": "lower", "found": "higher"},
}

Say = Callable[[str], None]


def _sweep(quick: bool, seed: int, say: Say) -> dict[str, Any]:
    from explorer.evaluation.bench import bench_sweep

    if quick:
        return bench_sweep(updates=500, warmup=500, numpy_updates=20, octomap_updates=10,
                           seed=seed, progress=say, repeats=3)
    return bench_sweep(seed=seed, progress=say)


def _memory(quick: bool, seed: int, say: Say) -> dict[str, Any]:
    from explorer.evaluation.bench import bench_memory

    return bench_memory(progress=say)


def _sim(quick: bool, seed: int, say: Say) -> dict[str, Any]:
    from sim.bench import run_sim_benchmark

    say("stepping the arm and finger against a box")
    return run_sim_benchmark(seed=seed)


def _sinking(quick: bool, seed: int, say: Say) -> dict[str, Any]:
    from sim.quiet import stdout_to_stderr
    from sim.sinking import run_sinking_benchmark

    say("pushing the finger onto a box top with each simulator setting")
    with stdout_to_stderr():
        return run_sinking_benchmark()


def _episode(strategy: str) -> Callable[[bool, int, Say], dict[str, Any]]:
    def run(quick: bool, seed: int, say: Say) -> dict[str, Any]:
        from explorer.evaluation.bench import bench_episode

        return bench_episode(seed=seed, progress=say, strategy=strategy,
                             budget=10.0 if quick else 30.0)

    return run


def _batch(quick: bool, seed: int, say: Say) -> dict[str, Any]:
    from explorer.evaluation.bench import bench_batch

    return bench_batch(seed=seed, progress=say)


def _planning(quick: bool, seed: int, say: Say) -> dict[str, Any]:
    from planners.bench import bench_planning

    say("planning queries with rrtstar and cost path_length")
    return bench_planning(planner="rrtstar", cost="path_length", seed=max(1, seed))


#: Every benchmark of ``explorer bench all``, by its key in a snapshot.
SUITE: dict[str, Callable[[bool, int, Say], dict[str, Any]]] = {
    "sweep": _sweep,
    "memory": _memory,
    "sim": _sim,
    "sinking": _sinking,
    "episode": _episode("planned"),
    "episode_scripted": _episode("scripted"),
    "batch": _batch,
    "planning": _planning,
}
#: What ``--quick`` runs (a few tens of seconds; CI's report): short versions.
QUICK = ("sweep", "sim", "episode", "episode_scripted")


def git_commit(where: Path | None = None) -> tuple[str, bool | None]:
    """``(commit, dirty)`` of the work tree at ``where`` (default: this package's).

    ``("unknown", None)`` outside a git checkout or without git.
    """
    cwd = where or Path(__file__).resolve().parents[2]
    try:
        head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=cwd, capture_output=True,
                              text=True, timeout=10, check=True).stdout.strip()
        status = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"],
                                cwd=cwd, capture_output=True, text=True, timeout=10,
                                check=True).stdout
    except (OSError, subprocess.SubprocessError):
        return "unknown", None
    return head, bool(status.strip())


def machine() -> dict[str, Any]:
    """What the figures depend on besides the code."""
    return {"python": platform.python_version(), "platform": platform.platform(),
            "processor": platform.machine(), "cpus": os.cpu_count()}


def snapshot(results: Mapping[str, Mapping[str, Any]], quick: bool,
             commit: tuple[str, bool | None] | None = None) -> dict[str, Any]:
    """One history entry holding ``results`` (benchmark key -> its JSON)."""
    head, dirty = git_commit() if commit is None else commit
    return {
        "schema": SCHEMA,
        "commit": head,
        "dirty": dirty,
        "date": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        "quick": quick,
        "machine": machine(),
        "benchmarks": {k: dict(v) for k, v in results.items()},
    }


def run_all(quick: bool = False, seed: int = 0, progress: Say | None = None,
            only: tuple[str, ...] | None = None) -> dict[str, Any]:
    """Run the suite (or :data:`QUICK`, or ``only``) and return its snapshot."""
    say = progress or (lambda _msg: None)
    keys = only or (QUICK if quick else tuple(SUITE))
    unknown = [k for k in keys if k not in SUITE]
    if unknown:
        raise InvalidInputError(f"unknown benchmarks {unknown}; known: {list(SUITE)}")
    results: dict[str, dict[str, Any]] = {}
    for n, key in enumerate(keys, 1):
        say(f"[{n}/{len(keys)}] {key}")
        t0 = time.perf_counter()
        results[key] = SUITE[key](quick, seed, say)
        results[key]["bench_wall_time_s"] = time.perf_counter() - t0
    return snapshot(results, quick)


def load(path: str | Path) -> dict[str, Any]:
    """A snapshot from ``path``, checked; a bad file raises with a one-line reason."""
    p = Path(path)
    try:
        data = json.loads(p.read_text())
    except FileNotFoundError:
        raise InvalidInputError(f"no benchmark snapshot at {p}") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InvalidInputError(f"{p} is not a benchmark snapshot: {exc}") from None
    if not isinstance(data, dict) or data.get("schema") != SCHEMA:
        raise InvalidInputError(f"{p} is not a {SCHEMA} snapshot (explorer bench all writes one)")
    if not isinstance(data.get("benchmarks"), dict):
        raise InvalidInputError(f"{p} has no benchmarks")
    return data


def compare(new: Mapping[str, Any], base: Mapping[str, Any]) -> list[dict[str, Any]]:
    """One row per figure of :data:`FIGURES` in both snapshots: values, ratio, verdict.

    ``ratio`` is new / baseline; ``better`` says whether that ratio is on the side
    the figure prefers (None for equal values or a zero baseline).
    """
    rows = []
    for bench, figures in FIGURES.items():
        a = base["benchmarks"].get(bench)
        b = new["benchmarks"].get(bench)
        if not isinstance(a, dict) or not isinstance(b, dict):
            continue
        for key, sense in figures.items():
            va, vb = a.get(key), b.get(key)
            if not isinstance(va, int | float) or not isinstance(vb, int | float):
                continue
            ratio = vb / va if va else None
            better = None
            if ratio is not None and ratio != 1.0:
                better = (ratio < 1.0) == (sense == "lower")
            rows.append({"benchmark": bench, "figure": key, "baseline": float(va),
                         "new": float(vb), "ratio": ratio, "prefer": sense, "better": better})
    return rows


def format_rows(rows: list[dict[str, Any]], new: Mapping[str, Any],
                base: Mapping[str, Any]) -> str:
    """The comparison as a plain-text table, headed by the two commits."""
    def commit(s: Mapping[str, Any]) -> str:
        c = str(s.get("commit", "unknown"))[:10]
        return c + ("+changes" if s.get("dirty") else "")

    lines = [f"baseline {commit(base)} ({base.get('date', '?')}) -> "
             f"new {commit(new)} ({new.get('date', '?')})",
             f"{'benchmark':<18} {'figure':<24} {'baseline':>12} {'new':>12} {'ratio':>7}  "]
    for r in rows:
        ratio = "-" if r["ratio"] is None else f"{r['ratio']:.3f}"
        mark = {True: "better", False: "worse", None: ""}[r["better"]]
        lines.append(f"{r['benchmark']:<18} {r['figure']:<24} {r['baseline']:>12.4g} "
                     f"{r['new']:>12.4g} {ratio:>7}  {mark} ({r['prefer']} is better)")
    if not rows:
        lines.append("(no figure in common)")
    return "\n".join(lines)
