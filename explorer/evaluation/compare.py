"""``explorer compare``: the same objects, seeds and budget under several strategies and costs.

Every combination (object x strategy x cost x seed) is one episode run by
:func:`run_compare_task` — with :func:`explorer.evaluation.episodes.run_episode`, the strategy
wrapped in :class:`explorer.strategies.recorded.RecordedStrategy` so the map's
Contact voxels are sampled during the episode. Costs apply to strategies whose options have
a ``cost`` (``planned``, and any ``module:Class`` strategy that declares one); others
run once with no cost. Written to ``out_dir``:

- ``episodes/<id>/episode.json`` and ``curve.csv`` (coverage against simulated time),
- ``compare.csv``: one row per episode (the batch table's columns),
- ``compare.md``: per object and strategy, medians over seeds of coverage, ratios
  to the ``random_probes`` baseline (guarded, held to the same rules) and to
  ``scripted``, and the worst rigid collisions,
  soundness violations and median planning time,
- ``coverage_time.png``: median coverage against simulated time per strategy
  (one panel per object).

A rerun into the same ``out_dir`` resumes: an episode whose folder holds its finished
files is read back, not run again (as ``explorer batch`` does).
"""

from __future__ import annotations

import json
import multiprocessing as mp
import traceback
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from itertools import product
from pathlib import Path
from typing import Any

import numpy as np

from explorer.evaluation.batch import (
    COLUMNS,
    check_budget,
    check_episodes,
    check_seed,
    check_unique,
)
from explorer.evaluation.tables import (
    BASELINES,
    markdown,
    noise_suffix,
    read_rows,
    summarize,
    tabulate,
    totals,
    write_csv,
)
from explorer.exceptions import InvalidInputError
from explorer.io.quiet import quiet_worker
from explorer.io.safe_write import atomic_write, staged

#: Simulated time [s] between coverage samples.
SAMPLE_INTERVAL = 1.0


@dataclass(frozen=True)
class CompareTask:
    """One episode of a comparison (JSON-ready)."""

    object: str
    strategy: str
    cost: str
    seed: int
    budget: float
    resolution: float = 0.001
    noise: str = "none"

    @property
    def label(self) -> str:
        """Strategy, cost and noise, as the table and the plot name it."""
        return (self.strategy + (f" [{self.cost}]" if self.cost else "")
                + noise_suffix(self.noise))

    @property
    def id(self) -> str:
        """Readable, unique identifier."""
        import hashlib

        key = json.dumps(asdict(self), sort_keys=True).encode()
        slug = "".join(ch if ch.isalnum() else "_" for ch in f"{self.object}-{self.strategy}")
        return f"{slug[:40]}-s{self.seed}-{hashlib.sha1(key).hexdigest()[:8]}"


def _strategy_takes_cost(name: str) -> bool:
    """Whether the strategy ``name`` has a ``cost`` option."""
    from dataclasses import fields

    from explorer.strategies import strategy_class

    return "cost" in {f.name for f in fields(strategy_class(name).options_class)}


def coverage_curve(samples: Sequence[tuple[float, np.ndarray]], placement: dict[str, Any],
                   target: tuple[list[float], list[float]], resolution: float
                   ) -> list[tuple[float, float]]:
    """Coverage (ground truth: :func:`~explorer.evaluation.metrics.coverage`) of each sample.

    Args:
        samples: ``(t [s], Contact voxel indices (n, 3))`` in the episode's grid.
        placement: the object placement of ``episode.json``.
        target: the target volume's corners [m].
        resolution: voxel edge [m].
    """
    from explorer.evaluation.metrics import CoverageScorer
    from explorer.evaluation.solids import placed_solid
    from explorer.map.voxel_map import Grid

    solid = placed_solid(placement)
    if solid is None:
        return []
    grid = Grid.from_bounds(np.asarray(target[0]), np.asarray(target[1]), resolution)
    score = CoverageScorer(grid, solid)
    return [(float(t), float(score(ijk) or 0.0)) for t, ijk in samples]


def run_compare_task(task: dict[str, Any], out_dir: str) -> dict[str, Any]:
    """Run one episode with coverage sampling and write its files; its row. Never raises."""
    t = CompareTask(**task)
    folder = Path(out_dir) / "episodes" / t.id
    row: dict[str, Any] = {"id": t.id, "object": t.object, "strategy": t.strategy,
                           "cost": t.cost, "seed": t.seed, "noise": t.noise, "label": t.label}
    finished = _finished(folder)
    if finished is not None:
        metrics, curve = finished
        row.update({k: metrics.get(k) for k in COLUMNS if k in metrics})
        row.update(status="ok", error="", curve=curve, resumed=True)
        return row
    try:
        from explorer.evaluation.episodes import run_episode, write_episode
        from explorer.runtime.config import EpisodeConfig, parse_object
        from explorer.strategies import make_strategy
        from explorer.strategies.recorded import RecordedStrategy

        inner_options = {"cost": t.cost} if t.cost else {}
        cfg = EpisodeConfig(object=parse_object(t.object), strategy=t.strategy,
                            strategy_options=inner_options, budget=t.budget,
                            resolution=t.resolution, seed=t.seed, noise=t.noise)
        recorder = RecordedStrategy(make_strategy(t.strategy, **inner_options), SAMPLE_INTERVAL)
        result = run_episode(cfg, strategy=recorder)
        samples = recorder.samples
        curve = coverage_curve(samples, result.object_placement, result.target, t.resolution)
        curve.append((float(result.metrics["sim_time_s"]), float(result.metrics["coverage"] or 0)))
        lines = "t_s,coverage\n" + "".join(f"{a:.3f},{b:.6f}\n" for a, b in curve)
        with staged(folder):  # all of an episode's files, or none
            write_episode(result, folder)
            atomic_write(folder / "curve.csv", lambda f: f.write(lines.encode()))
        row.update({k: result.metrics.get(k) for k in COLUMNS if k in result.metrics})
        row.update(status="ok", error="", curve=curve)
    except Exception as exc:  # recorded; the comparison goes on
        row.update(status="failed", error=f"{type(exc).__name__}: {exc}",
                   traceback=traceback.format_exc(), curve=[])
    return row


def _finished(folder: Path) -> tuple[dict[str, Any], list[tuple[float, float]]] | None:
    """The metrics and coverage curve of an episode a previous run finished, or None.

    An episode's files are written all or none (:func:`staged`), so a folder with both
    ``episode.json`` and ``curve.csv`` is a finished episode of the same task (the
    folder's name hashes the task).
    """
    ep, cv = folder / "episode.json", folder / "curve.csv"
    if not (ep.is_file() and cv.is_file()):
        return None
    try:
        metrics = json.loads(ep.read_text()).get("metrics", {})
        lines = cv.read_text().splitlines()[1:]
        curve = [(float(a), float(b)) for a, b in (ln.split(",") for ln in lines if ln)]
    except (OSError, ValueError):
        return None  # unreadable: run it again
    return metrics, curve


def _star(args: tuple[dict[str, Any], str]) -> dict[str, Any]:
    return run_compare_task(*args)


def tasks_of(objects: Sequence[str], strategies: Sequence[str], seeds: Sequence[int],
             budget: float, costs: Sequence[str] | None = None,
             noises: Sequence[str] = ("none",)) -> list[CompareTask]:
    """Every combination, in a fixed order; costs only for strategies that take one."""
    out = []
    for n, o, s in product(noises, objects, strategies):
        cs = list(costs) if (costs and _strategy_takes_cost(s)) else [""]
        for c, seed in product(cs, seeds):
            out.append(CompareTask(o, s, c, int(seed), float(budget), noise=n))
    return out


def check_compare(objects: Sequence[str], strategies: Sequence[str], seeds: Sequence[int],
                  budget: float, costs: Sequence[str] | None, noises: Sequence[str]) -> None:
    """Every part of a comparison, checked before anything runs (objects already expanded).

    Raises:
        InvalidInputError: (or the planners' plug-in errors) the first bad part, named.
    """
    from explorer.strategies import make_strategy

    if not (objects and strategies and seeds and noises):
        raise InvalidInputError("compare needs at least one object, strategy, seed and noise")
    check_budget(budget, "--budget")
    for seed in seeds:
        check_seed(seed, "each of --seeds")
    for what, items in (("--objects", objects), ("--strategies", strategies),
                        ("--seeds", seeds), ("--costs", costs or []), ("--noise", noises)):
        check_unique(items, what)
    check_episodes(objects, [], [""], noises, "compare")
    for s in strategies:
        if costs and _strategy_takes_cost(s):
            for c in costs:
                make_strategy(s, cost=c)
        else:
            make_strategy(s)


def compare(objects: list[str], strategies: list[str], seeds: list[int], budget: float,
            out_dir: Path, costs: list[str] | None = None, workers: int = 1,
            noises: Sequence[str] = ("none",),
            progress: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Run the comparison and write its table (CSV, Markdown) and plot; see the module doc.

    ``noises``: the sensor noise presets, each a set of rows (labelled ``@preset``).
    ``progress`` gets one line per finished episode. Everything is checked first
    (:func:`check_compare`): a bad part raises before anything runs or is written.

    Returns:
        ``{"rows": [...], "summary": [...], "files": {"csv", "markdown", "plot"}}``.
    """
    from explorer.runtime.config import expand_objects

    objects = expand_objects(objects)
    check_compare(objects, strategies, seeds, budget, costs, noises)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    tasks = tasks_of(objects, strategies, seeds, budget, costs, noises)
    payloads = [(asdict(t), str(out)) for t in tasks]

    def done(k: int, row: dict[str, Any]) -> dict[str, Any]:
        if progress is not None:
            state = "ok (finished by an earlier run)" if row.get("resumed") else row["status"]
            progress(f"[{k}/{len(payloads)}] {row['id']}: {state}")
        return row

    if workers <= 1:
        rows = [done(k + 1, _star(p)) for k, p in enumerate(payloads)]
    else:
        with mp.get_context("spawn").Pool(workers, quiet_worker) as pool:
            by_id = {}
            for k, row in enumerate(pool.imap_unordered(_star, payloads), start=1):
                by_id[row["id"]] = done(k, row)
        rows = [by_id[t.id] for t in tasks]
    summary = summarize(rows)
    files = {"csv": out / "compare.csv", "markdown": out / "compare.md",
             "plot": out / "coverage_time.png"}
    overall = totals(rows)
    write_csv(rows, files["csv"])
    text = markdown(summary, budget, seeds, overall)
    atomic_write(files["markdown"], lambda f: f.write(text.encode()))
    plot(rows, files["plot"])
    return {"rows": rows, "summary": summary, "totals": overall, "files": files}


def plot(rows: Sequence[dict[str, Any]], path: Path) -> Path:
    """Median coverage against simulated time per strategy label, one panel per object."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    objects = sorted({r["object"] for r in rows})
    labels = sorted({r["label"] for r in rows})
    fig, axes = plt.subplots(1, max(1, len(objects)), figsize=(4 * max(1, len(objects)), 3.4),
                             layout="constrained", squeeze=False)
    for ax, o in zip(axes[0], objects, strict=False):
        for lab in labels:
            curves = [r["curve"] for r in rows
                      if r["object"] == o and r["label"] == lab and r.get("curve")]
            if not curves:
                continue
            t_end = max(c[-1][0] for c in curves)
            grid = np.linspace(0.0, t_end, 61)
            ys = [np.interp(grid, [p[0] for p in c], [p[1] for p in c]) for c in curves]
            ax.plot(grid, np.median(ys, axis=0), label=lab)
        ax.set_title(o)
        ax.set_xlabel("simulated time [s]")
        ax.set_ylabel("coverage")
    axes[0][0].legend(fontsize=7)
    atomic_write(path, lambda f: fig.savefig(f, format="png", dpi=100))
    plt.close(fig)
    return path


__all__ = [
    "BASELINES",
    "CompareTask",
    "compare",
    "coverage_curve",
    "markdown",
    "noise_suffix",
    "plot",
    "read_rows",
    "run_compare_task",
    "summarize",
    "tabulate",
    "tasks_of",
    "totals",
]
