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

import csv
import io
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
from explorer.exceptions import InvalidInputError
from explorer.io.quiet import quiet_worker
from explorer.io.safe_write import atomic_write, staged

#: The strategies whose coverage the others are divided by, in the table's order.
BASELINES = ("random_probes", "scripted")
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


def noise_suffix(noise: str) -> str:
    """What a label says of its noise preset (nothing for ``none``)."""
    return "" if noise == "none" else f" @{noise}"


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
    _write_csv(rows, files["csv"])
    text = markdown(summary, budget, seeds, totals(rows))
    atomic_write(files["markdown"], lambda f: f.write(text.encode()))
    plot(rows, files["plot"])
    return {"rows": rows, "summary": summary, "totals": totals(rows), "files": files}


#: compare.csv's text columns; every other column is a number (empty: None).
_TEXT_COLUMNS = frozenset({"label", "id", "object", "strategy", "cost", "noise", "status",
                           "error"})
#: Its columns of counts.
_INT_COLUMNS = frozenset({"seed", "soundness_violations", "soundness_violations_centre",
                          "rigid_collisions", "contacts_detected", "contact_sets_localized",
                          "false_contacts", "map_nodes", "map_bytes"})


def read_rows(paths: Sequence[str | Path]) -> list[dict[str, Any]]:
    """The rows earlier comparisons wrote to their ``compare.csv``, typed again.

    An episode (its ``id``) in several files is taken from the last one. Raises
    :class:`~explorer.exceptions.InvalidInputError` for a file that is missing or is not
    a comparison table.
    """
    by_id: dict[str, dict[str, Any]] = {}
    for path in paths:
        p = Path(path)
        if not p.is_file():
            raise InvalidInputError(f"comparison table {p} does not exist")
        with open(p, newline="") as f:
            reader = csv.DictReader(f)
            need = {"label", "id", "object", "status"}
            if not need <= set(reader.fieldnames or ()):
                raise InvalidInputError(
                    f"{p} is not a comparison table (compare.csv): no {sorted(need)} columns")
            for k, raw in enumerate(reader, start=2):
                row: dict[str, Any] = {}
                for key, text in raw.items():
                    if key in _TEXT_COLUMNS:
                        row[key] = text or ""
                    elif text in ("", None):
                        row[key] = None
                    else:
                        try:
                            num = float(text)
                        except ValueError:
                            raise InvalidInputError(
                                f"{p} line {k}: column {key!r} is not a number: {text!r}"
                            ) from None
                        row[key] = int(num) if key in _INT_COLUMNS else num
                by_id[row["id"]] = row
    return list(by_id.values())


def tabulate(paths: Sequence[str | Path], out_dir: Path) -> dict[str, Any]:
    """``compare.csv`` and ``compare.md`` of the rows of earlier comparisons; nothing is run.

    For a comparison split over machines or sessions: each ran part of the grid, and their
    tables are joined here (no coverage plot: the curves stay in the parts' folders).
    """
    rows = read_rows(paths)
    if not rows:
        raise InvalidInputError("the comparison tables hold no rows")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    budget = max(float(r.get("sim_time_s") or 0.0) for r in rows)
    seeds = sorted({int(r["seed"]) for r in rows if r.get("seed") is not None})
    summary = summarize(rows)
    files = {"csv": out / "compare.csv", "markdown": out / "compare.md"}
    _write_csv(rows, files["csv"])
    text = markdown(summary, budget, seeds, totals(rows))
    atomic_write(files["markdown"], lambda f: f.write(text.encode()))
    return {"rows": rows, "summary": summary, "totals": totals(rows), "files": files}


def _write_csv(rows: Sequence[dict[str, Any]], path: Path) -> None:
    cols = ["label", *COLUMNS]
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=cols, extrasaction="ignore")
    w.writeheader()
    for r in rows:
        w.writerow({k: ("" if r.get(k) is None else r.get(k)) for k in cols})
    data = buf.getvalue().encode()
    atomic_write(path, lambda f: f.write(data))


def _median(values: Sequence[float | None]) -> float | None:
    v = [float(x) for x in values if x is not None]
    return float(np.median(v)) if v else None


def summarize(rows: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per object and strategy label: medians over seeds, baselines' ratios, worst safety."""
    groups: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for r in rows:
        groups.setdefault((r["object"], r["label"]), []).append(r)
    base = {(o, lab): _median([r.get("coverage") for r in rs if r["status"] == "ok"])
            for (o, lab), rs in groups.items()}
    out = []
    for (o, lab), rs in groups.items():
        ok = [r for r in rs if r["status"] == "ok"]
        cov = _median([r.get("coverage") for r in ok])
        entry: dict[str, Any] = {
            "object": o, "label": lab, "episodes": len(rs), "failed": len(rs) - len(ok),
            "coverage_median": cov,
            "coverage_min": min((r["coverage"] for r in ok if r.get("coverage") is not None),
                                default=None),
            "rigid_collisions_max": max((r.get("rigid_collisions") or 0 for r in ok), default=None),
            "soundness_violations_max": max(
                (r.get("soundness_violations") or 0 for r in ok), default=None),
            "finger_penetration_max_mm": max(
                (r["finger_penetration_max_mm"] for r in ok
                 if r.get("finger_penetration_max_mm") is not None), default=None),
            "planning_time_p50_s_max": max(
                (r["planning_time_p50_s"] for r in ok if r.get("planning_time_p50_s") is not None),
                default=None),
            "localized_median": _median([r.get("contact_sets_localized") for r in ok]),
            "coverage_5mm_median": _median([r.get("coverage_5mm") for r in ok]),
            "coverage_5mm_bound_median": _median([r.get("coverage_5mm_bound") for r in ok]),
            "contact_error_p95_mm_median": _median([r.get("contact_error_p95_mm") for r in ok]),
        }
        # ``random`` (unguarded) is a crash reference, never a denominator
        suffix = noise_suffix(str(rs[0].get("noise", "none")))
        for b in BASELINES:
            ref = base.get((o, b + suffix))
            entry[f"vs_{b}"] = (cov / ref if cov is not None and ref else None)
        out.append(entry)
    return out


def totals(rows: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per strategy label over every object and seed: the worst safety and the spread.

    Sums of cube-soundness violations (and centre ones) and rigid collisions (None where
    no row has the column: a table from before it was written), the deepest finger
    penetration, and the median and least ``coverage_5mm``, the median ``coverage`` and
    ``coverage_5mm_bound``, and the median and largest ``contact_error_p95_mm``.
    """
    def vals(rs: list[dict[str, Any]], key: str) -> list[float]:
        return [float(r[key]) for r in rs if r.get(key) is not None]

    groups: dict[str, list[dict[str, Any]]] = {}
    for r in rows:
        groups.setdefault(r["label"], []).append(r)
    out = []
    for lab, rs in groups.items():
        ok = [r for r in rs if r["status"] == "ok"]
        pen, p95, cov5 = (vals(ok, k) for k in (
            "finger_penetration_max_mm", "contact_error_p95_mm", "coverage_5mm"))
        out.append({
            "label": lab, "episodes": len(rs), "failed": len(rs) - len(ok),
            **{f"{k}_sum": (int(sum(v)) if (v := vals(ok, k)) else None) for k in (
                "soundness_violations", "soundness_violations_centre", "rigid_collisions")},
            "finger_penetration_max_mm": max(pen, default=None),
            "coverage_5mm_median": _median(cov5),
            "coverage_5mm_min": min(cov5, default=None),
            "coverage_5mm_bound_median": _median(vals(ok, "coverage_5mm_bound")),
            "coverage_median": _median(vals(ok, "coverage")),
            "contact_error_p95_mm_median": _median(p95),
            "contact_error_p95_mm_max": max(p95, default=None),
        })
    return out


def _fmt(v: Any, spec: str = ".4f") -> str:
    if v is None:
        return "–"
    if isinstance(v, float):
        return format(v, spec)
    return str(v)


def markdown(summary: Sequence[dict[str, Any]], budget: float, seeds: Sequence[int],
             overall: Sequence[dict[str, Any]] | None = None) -> str:
    """The comparison table in Markdown; with ``overall`` (:func:`totals`), that table first."""
    head = ("| object | strategy | episodes | coverage (median) | coverage (min) "
            "| x random_probes "
            "| x scripted | localized (median) | rigid collisions (max) "
            "| soundness violations (max) | finger penetration [mm] (max) "
            "| planning p50 [s] (max) | coverage_5mm (median) | coverage_5mm_bound (median) "
            "| contact error p95 [mm] (median) |\n"
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n")
    lines = [f"Budget {budget:g} s simulated, seeds {list(seeds)}.\n\n"]
    if overall:
        lines.append(
            "Every object and seed, per strategy:\n\n"
            "| strategy | episodes | cube-soundness violations (sum) | centre violations (sum) "
            "| rigid collisions (sum) | finger penetration [mm] (max) "
            "| coverage_5mm (median) | coverage_5mm (min) | coverage_5mm_bound (median) "
            "| coverage (median) | contact error p95 [mm] (median) "
            "| contact error p95 [mm] (max) |\n"
            "|---|---|---|---|---|---|---|---|---|---|---|---|\n")
        for e in overall:
            lines.append(
                f"| {e['label']} | {e['episodes']}"
                f"{' (' + str(e['failed']) + ' failed)' if e['failed'] else ''} "
                f"| {_fmt(e['soundness_violations_sum'])} "
                f"| {_fmt(e['soundness_violations_centre_sum'])} "
                f"| {_fmt(e['rigid_collisions_sum'])} "
                f"| {_fmt(e['finger_penetration_max_mm'], '.3f')} "
                f"| {_fmt(e['coverage_5mm_median'])} | {_fmt(e['coverage_5mm_min'])} "
                f"| {_fmt(e['coverage_5mm_bound_median'])} | {_fmt(e['coverage_median'])} "
                f"| {_fmt(e['contact_error_p95_mm_median'], '.1f')} "
                f"| {_fmt(e['contact_error_p95_mm_max'], '.1f')} |\n")
        lines.append("\nPer object and strategy, medians over seeds:\n\n")
    lines.append(head)
    for e in summary:
        lines.append(
            f"| {e['object']} | {e['label']} | {e['episodes']}"
            f"{' (' + str(e['failed']) + ' failed)' if e['failed'] else ''} "
            f"| {_fmt(e['coverage_median'])} | {_fmt(e['coverage_min'])} "
            f"| {_fmt(e['vs_random_probes'], '.2f')} | {_fmt(e['vs_scripted'], '.2f')} "
            f"| {_fmt(e['localized_median'], '.1f')} | {_fmt(e['rigid_collisions_max'])} "
            f"| {_fmt(e['soundness_violations_max'])} "
            f"| {_fmt(e['finger_penetration_max_mm'], '.2f')} "
            f"| {_fmt(e['planning_time_p50_s_max'], '.3f')} "
            f"| {_fmt(e['coverage_5mm_median'])} | {_fmt(e['coverage_5mm_bound_median'])} "
            f"| {_fmt(e['contact_error_p95_mm_median'], '.1f')} |\n")
    return "".join(lines)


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
    "CompareTask",
    "compare",
    "coverage_curve",
    "markdown",
    "plot",
    "read_rows",
    "run_compare_task",
    "summarize",
    "tabulate",
    "tasks_of",
    "totals",
]
