"""``explorer batch GRID.toml``: a grid of episodes, resumable, local or on Ray.

The grid file (TOML)::

    budget = 30.0            # simulated seconds per episode
    resolution = 0.001       # [m]
    objects = ["box", "cylinder:0.025,0.08", "l_block"]   # --object forms; "gen:test":
                                                          # the 20 generated test objects
    strategies = ["scripted", "random"]
    costs = [""]             # cost specs for planning strategies ("" = none)
    seeds = [0, 1, 2]
    noise = ["none"]

Every combination is one episode, run by :func:`run_task` — the one code path
for the local process pool and for Ray. Each episode writes
``OUT/episodes/<id>/episode.json`` and ``map.npz``; an episode whose
``episode.json`` exists is skipped on a rerun (resume). A failing episode
writes ``error.json`` with its error instead and does not stop the others
(it is retried on a rerun). The results table is ``OUT/results.csv`` (and
``results.parquet`` when pandas with a parquet engine is installed), with a
comparison plot ``OUT/coverage.png``.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import math
import tomllib
import traceback
from collections.abc import Callable, Iterable, Sequence
from dataclasses import asdict, dataclass
from itertools import product
from pathlib import Path
from typing import Any

from explorer.evaluation.episodes import HEADLINE_METRICS
from explorer.exceptions import InvalidInputError
from explorer.io.quiet import quiet_worker
from explorer.io.safe_write import atomic_write, staged

#: Largest grid file read.
MAX_GRID_BYTES = 1 << 20

COLUMNS = (
    "id",
    "object",
    "strategy",
    "cost",
    "seed",
    "noise",
    "status",
    "error",
    *HEADLINE_METRICS,
    "soundness_violations_centre",
    "finger_sinking_max_mm",
    "wall_time_s",
    "real_time_factor",
    "planning_time_p50_s",
)


#: The files a batch writes at its top (each episode's own are in ``episodes/<id>/``).
OUTPUT_FILES = ("results.csv", "results.parquet", "coverage.png")
#: Longest episode [simulated s]: a day.
MAX_BUDGET = 86400.0
#: Finest and coarsest voxel [m] (the finger's links are 20 mm wide).
MIN_RESOLUTION, MAX_RESOLUTION = 0.0002, 0.02
MAX_SEED = 2**32 - 1


def check_seed(value: Any, what: str = "seed") -> int:
    """A seed: an integer in [0, 2**32)."""
    if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value <= MAX_SEED:
        raise InvalidInputError(f"{what} must be an integer in [0, {MAX_SEED}], got {value!r}")
    return value


def check_budget(value: Any, what: str = "budget") -> float:
    """A budget: a number of simulated seconds in (0, MAX_BUDGET]."""
    ok = isinstance(value, int | float) and not isinstance(value, bool)
    if not (ok and math.isfinite(value) and 0 < value <= MAX_BUDGET):
        raise InvalidInputError(
            f"{what} must be a positive number of simulated seconds, at most {MAX_BUDGET:g}, "
            f"got {value!r}"
        )
    return float(value)


def check_resolution(value: Any, what: str = "resolution") -> float:
    """A voxel edge: a number in [MIN_RESOLUTION, MAX_RESOLUTION] metres."""
    ok = isinstance(value, int | float) and not isinstance(value, bool)
    if not (ok and math.isfinite(value) and MIN_RESOLUTION <= value <= MAX_RESOLUTION):
        raise InvalidInputError(
            f"{what} must be a positive length from {MIN_RESOLUTION:g} to {MAX_RESOLUTION:g} m, "
            f"got {value!r}"
        )
    return float(value)


def check_unique(items: Sequence[Any], what: str) -> None:
    """Refuse a list that names an entry twice (it would run the same episodes twice)."""
    seen: set[Any] = set()
    twice = [x for x in items if x in seen or seen.add(x)]  # type: ignore[func-returns-value]
    if twice:
        raise InvalidInputError(f"{what} names {sorted(set(map(str, twice)))} more than once")


def check_episodes(objects: Sequence[str], strategies: Sequence[str], costs: Sequence[str],
                   noise: Sequence[str], where: str) -> None:
    """Every object, strategy (with each cost it takes) and noise preset of a grid, built once.

    Raises:
        InvalidInputError: (or the planners' plug-in errors) the first bad one, named.
    """
    from dataclasses import fields

    from explorer.runtime.config import parse_object
    from explorer.strategies import make_strategy, strategy_class
    from sim.noise import NOISE_PRESETS

    for o in objects:
        parse_object(o)
    bad = [n for n in noise if n not in NOISE_PRESETS]
    if bad:
        raise InvalidInputError(f"{where}: unknown noise {bad}; known: {list(NOISE_PRESETS)}")
    for s in strategies:
        takes_cost = "cost" in {f.name for f in fields(strategy_class(s).options_class)}
        for c in costs:
            if c and takes_cost:
                make_strategy(s, cost=c)
            elif c:
                raise InvalidInputError(f"{where}: strategy {s!r} takes no cost, got {c!r}")
            else:
                make_strategy(s)


@dataclass(frozen=True)
class Task:
    """One episode of a grid (JSON-ready; sent to workers as is)."""

    object: str
    strategy: str
    cost: str
    seed: int
    noise: str
    budget: float
    resolution: float

    @property
    def id(self) -> str:
        """Stable, readable identifier of the episode."""
        key = json.dumps(asdict(self), sort_keys=True).encode()
        digest = hashlib.sha1(key).hexdigest()[:8]
        slug = "".join(ch if ch.isalnum() else "_" for ch in f"{self.object}-{self.strategy}")
        return f"{slug[:40]}-s{self.seed}-{digest}"


def load_grid(path: str | Path) -> list[Task]:
    """The tasks of a grid file, in a fixed order.

    Raises:
        InvalidInputError: unreadable TOML, unknown keys, or bad values.
    """
    p = Path(path)
    try:
        if not p.is_file():
            raise InvalidInputError(
                f"grid file {p} " + ("is not a file" if p.exists() else "does not exist")
            )
        if p.stat().st_size > MAX_GRID_BYTES:
            raise InvalidInputError(f"grid file {p} is over {MAX_GRID_BYTES >> 20} MiB")
        doc = tomllib.loads(p.read_bytes().decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise InvalidInputError(f"grid file {p} is not text (UTF-8 TOML)") from exc
    except OSError as exc:
        raise InvalidInputError(f"grid file {p} cannot be read: {exc.strerror}") from exc
    except tomllib.TOMLDecodeError as exc:
        raise InvalidInputError(f"grid file {p} is not valid TOML: {exc}") from exc
    known = {"budget", "resolution", "objects", "strategies", "costs", "seeds", "noise"}
    unknown = sorted(set(doc) - known)
    if unknown:
        raise InvalidInputError(f"grid file {p}: unknown keys {unknown}; known: {sorted(known)}")

    def strings(key: str, default: list[str]) -> list[str]:
        v = doc.get(key, default)
        if not isinstance(v, list) or not v or not all(isinstance(s, str) for s in v):
            raise InvalidInputError(f"grid file {p}: {key!r} must be a non-empty list of strings")
        return v

    seeds = doc.get("seeds", [0])
    if not isinstance(seeds, list) or not seeds:
        raise InvalidInputError(f"grid file {p}: 'seeds' must be a non-empty list of integers")
    for s in seeds:
        check_seed(s, f"grid file {p}: each of 'seeds'")
    budget = check_budget(doc.get("budget", 30.0), f"grid file {p}: 'budget'")
    resolution = check_resolution(doc.get("resolution", 0.001), f"grid file {p}: 'resolution'")
    from explorer.runtime.config import expand_objects

    objects = expand_objects(strings("objects", ["box"]))
    strategies, costs = strings("strategies", ["scripted"]), strings("costs", [""])
    noise = strings("noise", ["none"])
    for key, items in (("objects", objects), ("strategies", strategies), ("costs", costs),
                       ("seeds", seeds), ("noise", noise)):
        check_unique(items, f"grid file {p}: {key!r}")
    # a bad object, strategy or cost is a bad grid, found before anything runs
    check_episodes(objects, strategies, costs, noise, f"grid file {p}")
    return [
        Task(o, s, c, int(seed), n, budget, resolution)
        for o, s, c, seed, n in product(objects, strategies, costs, seeds, noise)
    ]


def run_task(task: dict[str, Any], out_dir: str) -> dict[str, Any]:
    """Run one episode and write its files; returns its row. Never raises."""
    t = Task(**task)
    folder = Path(out_dir) / "episodes" / t.id
    row: dict[str, Any] = {
        "id": t.id,
        "object": t.object,
        "strategy": t.strategy,
        "cost": t.cost,
        "seed": t.seed,
        "noise": t.noise,
    }
    try:
        from explorer.evaluation.episodes import run_episode, write_outputs
        from explorer.runtime.config import episode_config, parse_object

        cfg = episode_config(
            parse_object(t.object), t.strategy, t.cost, t.budget, t.resolution, t.seed, t.noise
        )
        result = run_episode(cfg)
        with staged(folder):  # all of an episode's files, or none
            write_outputs(result, folder, figure=False)
        (folder / "error.json").unlink(missing_ok=True)
        row.update({k: result.metrics.get(k) for k in COLUMNS if k in result.metrics})
        row.update(status="ok", error="")
    except Exception as exc:  # recorded, the batch goes on
        folder.mkdir(parents=True, exist_ok=True)
        info = {"error": f"{type(exc).__name__}: {exc}", "traceback": traceback.format_exc()}
        text = json.dumps(info, indent=2) + "\n"
        atomic_write(folder / "error.json", lambda f: f.write(text.encode()))
        row.update(status="failed", error=info["error"])
    return row


def _finished_row(task: Task, out_dir: Path) -> dict[str, Any] | None:
    path = out_dir / "episodes" / task.id / "episode.json"
    if not path.is_file():
        return None
    metrics = json.loads(path.read_text()).get("metrics", {})
    row: dict[str, Any] = {
        "id": task.id,
        "object": task.object,
        "strategy": task.strategy,
        "cost": task.cost,
        "seed": task.seed,
        "noise": task.noise,
        "status": "ok",
        "error": "",
    }
    row.update({k: metrics.get(k) for k in COLUMNS if k in metrics})
    return row


def run_batch(
    tasks: Sequence[Task],
    out_dir: str | Path,
    workers: int = 1,
    ray_address: str | None = None,
    progress: Callable[[int, int], None] | None = None,
    pool: bool = False,
) -> list[dict[str, Any]]:
    """Run the tasks not yet finished in ``out_dir``; returns every task's row, in order.

    With one worker the episodes run in this process unless ``pool`` asks for a
    (one-process) pool, as benchmarks do to compare like with like.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    rows: dict[str, dict[str, Any]] = {}
    todo = []
    for t in tasks:
        done = _finished_row(t, out)
        if done is None:
            todo.append(t)
        else:
            rows[t.id] = done
    total = len(tasks)
    if progress:
        progress(len(rows), total)
    for row in _execute(todo, str(out), workers, ray_address, pool):
        rows[row["id"]] = row
        if progress:
            progress(len(rows), total)
    ordered = [rows[t.id] for t in tasks]
    write_table(ordered, out)
    return ordered


def _execute(
    todo: Sequence[Task], out: str, workers: int, ray_address: str | None, pool: bool
) -> Iterable[dict[str, Any]]:
    payloads = [asdict(t) for t in todo]
    if not payloads:
        return
    if ray_address is not None:
        try:
            import ray
        except ImportError as exc:
            raise InvalidInputError("--ray needs Ray: pip install -e '.[cluster]'") from exc
        ray.init(address=ray_address, ignore_reinit_error=True, log_to_driver=False)
        remote = ray.remote(run_task)
        pending = [remote.remote(p, out) for p in payloads]
        while pending:
            ready, pending = ray.wait(pending, num_returns=1)
            yield ray.get(ready[0])
        return
    if workers <= 1 and not pool:
        for p in payloads:
            yield run_task(p, out)
        return
    import multiprocessing as mp

    with mp.get_context("spawn").Pool(max(1, workers), quiet_worker) as procs:
        yield from procs.imap_unordered(_run_task_star, [(p, out) for p in payloads])


def _run_task_star(args: tuple[dict[str, Any], str]) -> dict[str, Any]:
    return run_task(*args)


def write_table(rows: Sequence[dict[str, Any]], out: Path) -> dict[str, Path]:
    """``results.csv`` (always), ``results.parquet`` (if possible), ``coverage.png``."""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(COLUMNS), extrasaction="ignore")
    w.writeheader()
    for r in rows:
        w.writerow({k: ("" if r.get(k) is None else r.get(k)) for k in COLUMNS})
    data = buf.getvalue().encode()
    atomic_write(out / "results.csv", lambda f: f.write(data))
    files = {"csv": out / "results.csv"}
    try:
        import pandas as pd

        frame = pd.DataFrame([{k: r.get(k) for k in COLUMNS} for r in rows])
        atomic_write(out / "results.parquet", lambda f: frame.to_parquet(f))
        files["parquet"] = out / "results.parquet"
    except Exception:  # pandas or its parquet engine missing: CSV only
        pass
    files["plot"] = _plot(rows, out / "coverage.png")
    return files


def _plot(rows: Sequence[dict[str, Any]], path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    groups: dict[str, list[float]] = {}
    for r in rows:
        if r.get("status") == "ok" and r.get("coverage") is not None:
            label = r["strategy"] + (f" [{r['cost']}]" if r.get("cost") else "")
            groups.setdefault(label, []).append(float(r["coverage"]))
    fig, ax = plt.subplots(figsize=(6, 4), layout="constrained")
    labels = sorted(groups)
    ax.boxplot([groups[k] for k in labels] or [[0.0]], tick_labels=labels or ["(none)"])
    ax.set_ylabel("coverage (fraction of the surface localized)")
    ax.set_title(f"{len(rows)} episodes")
    atomic_write(path, lambda f: fig.savefig(f, format="png", dpi=100))
    plt.close(fig)
    return path
