"""What each ``explorer`` subcommand does, once its flags are parsed (:mod:`.parser`).

Each handler takes the parsed arguments, imports what it needs (so ``explorer --help``
stays fast), prints its result on stdout and returns the exit code; bad input raises
the package's error, which :func:`explorer.cli.main.main` turns into exit 2.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path
from typing import Any

from explorer.exceptions import InvalidInputError

BENCHMARKS = ("sweep", "memory", "sim", "sinking", "episode", "batch", "planning", "all",
              "compare")


def progress(msg: str) -> None:
    """One line of progress on stderr."""
    print(f"explorer: {msg}", file=sys.stderr, flush=True)


def bench(args: argparse.Namespace) -> int:
    """``explorer bench WHAT``: one benchmark, one JSON line on stdout."""
    from explorer.cli import checks

    checks.seed(args.seed)
    if args.what in ("all", "compare"):
        return _bench_history(args)
    if args.snapshot is not None:
        raise InvalidInputError(f"bench {args.what} takes no file (only 'compare' does)")
    result: dict[str, Any]
    if args.what == "sweep":
        from explorer.evaluation.bench import bench_sweep

        result = bench_sweep(seed=args.seed, progress=progress)
    elif args.what == "memory":
        from explorer.evaluation.bench import bench_memory

        result = bench_memory(progress=progress)
    elif args.what == "sim":
        from sim.bench import run_sim_benchmark

        progress("stepping the arm and finger against a box")
        result = run_sim_benchmark(seed=args.seed)
    elif args.what == "sinking":
        from sim.quiet import stdout_to_stderr
        from sim.sinking import run_sinking_benchmark

        progress("pushing the finger onto a box top with each simulator setting")
        with stdout_to_stderr():
            result = run_sinking_benchmark()
    elif args.what == "episode":
        from explorer.evaluation.bench import bench_episode
        from explorer.strategies import make_strategy

        make_strategy(args.strategy)  # a bad name fails before any output
        if args.record:
            from explorer.io.rerun_log import require_rerun

            require_rerun()
        result = bench_episode(seed=args.seed, progress=progress, strategy=args.strategy,
                               record=args.record)
    elif args.what == "batch":
        from explorer.evaluation.bench import bench_batch

        result = bench_batch(seed=args.seed, progress=progress)
    else:
        from planners.algorithms import algorithm
        from planners.bench import bench_planning
        from planners.costs import parse_cost

        algorithm(args.planner), parse_cost(args.cost)  # a bad name fails before any output
        progress(f"planning queries with {args.planner} and cost {args.cost}")
        result = bench_planning(planner=args.planner, cost=args.cost, seed=max(1, args.seed))
        result["benchmark"] = "planning"
    print(json.dumps(result))
    return 0


def _bench_history(args: argparse.Namespace) -> int:
    """``explorer bench all`` (one snapshot of every benchmark) and ``bench compare``."""
    from explorer.evaluation import history
    from explorer.io.safe_write import atomic_write, check_destination

    if args.what == "compare":
        if args.snapshot is None:
            raise InvalidInputError("bench compare needs the snapshot to compare: "
                                    "explorer bench compare NEW.json [--baseline FILE]")
        new = history.load(args.snapshot)
        base = history.load(args.baseline or history.BASELINE)
        rows = history.compare(new, base)
        print(history.format_rows(rows, new, base))
        return 0
    if args.snapshot is not None:
        raise InvalidInputError("bench all takes no file; write the snapshot with --out FILE")
    out = None if args.out is None else check_destination(args.out)  # before any work
    snap = history.run_all(quick=args.quick, seed=args.seed, progress=progress)
    text = json.dumps(snap)
    if out is not None:
        atomic_write(out, lambda f: f.write((json.dumps(snap, indent=1) + "\n").encode()))
        progress(f"snapshot written to {out}")
    print(text)
    return 0


def episode_config_of(args: argparse.Namespace) -> Any:
    """The :class:`~explorer.runtime.config.EpisodeConfig` of ``explorer run``'s flags, checked."""
    from explorer.cli import checks
    from explorer.runtime.config import (
        episode_config,
        parse_contact_radius,
        parse_friction,
        parse_object,
        parse_options,
    )
    from explorer.strategies import make_strategy
    from sim.objects import build_shape

    checks.seed(args.seed)
    checks.budget(args.budget)
    checks.resolution(args.resolution)
    obj = parse_object(args.object, args.position, args.yaw, args.scale)
    if obj["kind"] == "mesh":
        shape = checks.mesh_file(obj)  # a bad file fails here, exit 2
        note = getattr(shape, "repaired", None)
        if note:
            progress(f"object file {obj['path']}: repaired ({note})")
    else:
        shape = build_shape(obj)
    cfg = episode_config(
        obj, args.strategy, args.cost, args.budget, args.resolution, args.seed, args.noise,
        parse_friction(args.friction_cone), getattr(args, "target", None),
    )  # fmt: skip
    if getattr(args, "object_skin", None) is not None:
        cfg = dataclasses.replace(cfg, object_skin=args.object_skin)
    if getattr(args, "contact_radius", None) is not None:
        cfg = dataclasses.replace(cfg, contact_radius=parse_contact_radius(args.contact_radius))
    if getattr(args, "option", None):
        cfg = dataclasses.replace(cfg, strategy_options={**cfg.strategy_options,
                                                         **parse_options(args.option)})
    if getattr(args, "record", None) is not None:
        from explorer.io.rerun_log import check_record_path, require_rerun

        require_rerun()
        cfg = dataclasses.replace(cfg, record_rate=args.record_rate)
        if args.record:  # a path; without one, explorer run records into its --out folder
            cfg = dataclasses.replace(cfg, record=str(check_record_path(args.record)))
    checks.episode(cfg, shape)
    make_strategy(cfg.strategy, **cfg.strategy_options)  # fail early on a bad name or options
    return cfg


def run(args: argparse.Namespace) -> int:
    """``explorer run``: one episode, its files and a summary."""
    from explorer.cli.run import OUTPUT_FILES, default_out_dir, run_and_write
    from explorer.cli.run import summary as run_summary
    from explorer.io.recording import RECORDING_FILE
    from explorer.io.safe_write import check_folder

    cfg = episode_config_of(args)
    out = Path(args.out) if args.out else default_out_dir(cfg)
    into_out = args.record == ""  # --record without a path: OUT/episode.rrd
    check_folder(out, (*OUTPUT_FILES, RECORDING_FILE) if into_out else OUTPUT_FILES)
    if into_out:
        out.mkdir(parents=True, exist_ok=True)  # the recorder writes there from the start
        cfg = dataclasses.replace(cfg, record=str(out / RECORDING_FILE))
    result, files = run_and_write(cfg, out, quiet=args.quiet)
    print(run_summary(result, files))
    return 0


def replay(args: argparse.Namespace) -> int:
    """``explorer replay EPISODE_DIR``: the episode's Rerun recording, from its files."""
    from explorer.io.trajectory import replay as write_replay

    print(f"recording: {write_replay(args.episode, args.out)}")
    return 0


def batch(args: argparse.Namespace) -> int:
    """``explorer batch GRID``: a resumable grid of episodes."""
    from tqdm import tqdm

    from explorer.cli import checks
    from explorer.evaluation.batch import OUTPUT_FILES, load_grid, run_batch
    from explorer.io.safe_write import check_folder

    checks.workers(args.workers)
    tasks = load_grid(args.grid)
    check_folder(args.out, OUTPUT_FILES)
    if args.ray is not None:
        import importlib.util

        if importlib.util.find_spec("ray") is None:
            raise InvalidInputError("--ray needs Ray: pip install -e '.[cluster]'")
    bar = tqdm(total=len(tasks), unit="episode", file=sys.stderr, dynamic_ncols=True)

    def progress(done: int, total: int) -> None:
        bar.update(done - bar.n)

    try:
        rows = run_batch(tasks, args.out, args.workers, args.ray, progress)
    finally:
        bar.close()
    failed = [r for r in rows if r.get("status") != "ok"]
    table = Path(args.out) / "results.csv"
    print(f"{len(rows) - len(failed)} episodes ok, {len(failed)} failed; table: {table}")
    for r in failed:
        print(f"failed: {r['id']}: {r['error']}")
    return 0


def grasps(args: argparse.Namespace) -> int:
    """``explorer grasps MAP``: grasp candidates on a map, optionally tried in simulation."""
    from explorer.cli import checks
    from explorer.grasping import episode_object, plan, try_grasps, write_grasps
    from explorer.io.safe_write import check_folder, staged_folder

    map_path = Path(args.map)
    checks.seed(args.seed)
    if args.trial and not 1 <= args.top <= 1000:
        raise InvalidInputError(f"--top must be in [1, 1000], got {args.top}")
    placement = episode_object(map_path) if args.trial else None  # before any work
    out = Path(args.out) if args.out else map_path.parent
    check_folder(out, ("grasps.json", "grasps.png"))
    result = plan(map_path)
    with staged_folder(out) as tmp:  # grasps.png is not written through atomic_write
        written = write_grasps(result.candidates, tmp, map_path)
    files = [out / p.name for p in written]
    summary: dict[str, Any] = {"grasps": len(result.candidates), "file": str(files[0])}
    if not result.candidates:
        summary["message"] = result.message
    if args.trial:
        assert placement is not None
        trial = try_grasps(result.candidates, placement, top=args.top, seed=args.seed)
        summary.update(
            {
                "success_rate": trial["success_rate"],
                "tried": trial["tried"],
                "succeeded": trial["succeeded"],
            }
        )
    if args.json:
        print(json.dumps(summary))
    else:
        if not result.candidates:
            print(result.message)
        print(f"{len(result.candidates)} grasp candidates -> {files[0]}")
        if args.trial:
            rate = summary["success_rate"]
            shown = "n/a" if rate is None else f"{rate:.0%}"
            print(f"simulated trial: {summary['succeeded']}/{summary['tried']} succeeded ({shown})")
    return 0


def compare(args: argparse.Namespace) -> int:
    """``explorer compare``: the same objects and seeds under several strategies."""
    from explorer.cli import checks
    from explorer.evaluation.compare import compare

    checks.workers(args.workers)
    checks.budget(args.budget)
    from explorer.io.safe_write import check_folder

    check_folder(args.out, ("compare.csv", "compare.md", "coverage_time.png"))
    if args.from_csv:
        from explorer.evaluation.tables import tabulate

        joined = tabulate(args.from_csv, Path(args.out))
        print(f"{len(joined['rows'])} episodes from {len(args.from_csv)} tables")
        for name, path in joined["files"].items():
            print(f"{name}: {path}")
        return 0
    result = compare(
        args.objects,
        args.strategies,
        args.seeds,
        args.budget,
        Path(args.out),
        costs=args.costs,
        workers=args.workers,
        noises=args.noise,
        progress=progress,
    )
    for name, path in result["files"].items():
        print(f"{name}: {path}")
    return 0


def reproduce(args: argparse.Namespace) -> int:
    """``explorer reproduce jentoft2011``: the paper's planar experiment."""
    from explorer.evaluation.reproduce import reproduce_jentoft2011
    from sim.noise import NOISE_PRESETS

    bad = [n for n in args.noise if n not in NOISE_PRESETS]
    if bad:
        raise InvalidInputError(f"unknown noise presets {bad}; known: {list(NOISE_PRESETS)}")
    from explorer.io.safe_write import check_folder, staged

    check_folder(args.out, ("table.json",))
    with staged(args.out):
        reproduce_jentoft2011(Path(args.out), progress=progress, extra_noise=tuple(args.noise))
    print(Path(args.out) / "table.json")
    return 0


def export(args: argparse.Namespace) -> int:
    """``explorer export MAP --format F``: a map for other tools."""
    from explorer.io.export import export_map

    path = export_map(args.map, args.format, args.out)
    print(path)
    return 0
