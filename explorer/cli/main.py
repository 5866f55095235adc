"""The ``explorer`` command line.

Progress goes to stderr, results to stdout (benchmarks print one JSON line).
Exit codes: 0 success, 2 bad input (one-line reason), 1 internal failure.
"""

from __future__ import annotations

import argparse
import faulthandler
import json
import signal
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from explorer.exceptions import ExplorerError, InvalidInputError, MapFormatError
from sim.quiet import import_pybullet_quietly

BENCHMARKS = ("sweep", "memory", "sim", "episode", "batch", "planning")


def _progress(msg: str) -> None:
    print(f"explorer: {msg}", file=sys.stderr, flush=True)


def _bench(args: argparse.Namespace) -> int:
    result: dict[str, Any]
    if args.what == "sweep":
        from explorer.evaluation.bench import bench_sweep

        result = bench_sweep(seed=args.seed, progress=_progress)
    elif args.what == "memory":
        from explorer.evaluation.bench import bench_memory

        result = bench_memory(progress=_progress)
    elif args.what == "sim":
        from sim.bench import run_sim_benchmark

        _progress("stepping the arm and finger against a box")
        result = run_sim_benchmark(seed=args.seed)
    elif args.what == "episode":
        from explorer.evaluation.bench import bench_episode

        result = bench_episode(seed=args.seed, progress=_progress)
    elif args.what == "batch":
        from explorer.evaluation.bench import bench_batch

        result = bench_batch(seed=args.seed, progress=_progress)
    else:
        from planners.algorithms import algorithm
        from planners.bench import bench_planning
        from planners.costs import parse_cost

        algorithm(args.planner), parse_cost(args.cost)  # a bad name fails before any output
        _progress(f"planning queries with {args.planner} and cost {args.cost}")
        result = bench_planning(planner=args.planner, cost=args.cost, seed=max(1, args.seed))
        result["benchmark"] = "planning"
    print(json.dumps(result))
    return 0


def _config(args: argparse.Namespace) -> Any:
    from explorer.runtime.config import episode_config, parse_friction, parse_object
    from explorer.strategies import make_strategy

    obj = parse_object(args.object, args.position, args.yaw, args.scale)
    cfg = episode_config(
        obj, args.strategy, args.cost, args.budget, args.resolution, args.seed, args.noise,
        parse_friction(args.friction_cone),
    )  # fmt: skip
    make_strategy(cfg.strategy, **cfg.strategy_options)  # fail early on a bad name or options
    return cfg


def _run(args: argparse.Namespace) -> int:
    from explorer.cli.run import run_and_write, summary

    cfg = _config(args)
    out = Path(args.out) if args.out else None
    result, files = run_and_write(cfg, out, quiet=args.quiet)
    print(summary(result, files))
    return 0


def _batch(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from explorer.evaluation.batch import load_grid, run_batch

    tasks = load_grid(args.grid)
    if args.workers < 1:
        raise InvalidInputError(f"--workers must be >= 1, got {args.workers}")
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


def _grasps(args: argparse.Namespace) -> int:
    from explorer.grasping import episode_object, plan, try_grasps, write_grasps

    map_path = Path(args.map)
    result = plan(map_path)
    out = Path(args.out) if args.out else map_path.parent
    files = write_grasps(result.candidates, out, map_path)
    summary: dict[str, Any] = {"grasps": len(result.candidates), "file": str(files[0])}
    if not result.candidates:
        summary["message"] = result.message
    if args.trial:
        if args.top < 1:
            raise InvalidInputError(f"--top must be >= 1, got {args.top}")
        trial = try_grasps(
            result.candidates, episode_object(map_path), top=args.top, seed=args.seed
        )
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


def _compare(args: argparse.Namespace) -> int:
    from explorer.evaluation.compare import compare

    if args.workers < 1:
        raise InvalidInputError(f"--workers must be >= 1, got {args.workers}")
    result = compare(
        args.objects,
        args.strategies,
        args.seeds,
        args.budget,
        Path(args.out),
        costs=args.costs,
        workers=args.workers,
    )
    for name, path in result["files"].items():
        print(f"{name}: {path}")
    return 0


def _reproduce(args: argparse.Namespace) -> int:
    from explorer.evaluation.reproduce import reproduce_jentoft2011
    from sim.noise import NOISE_PRESETS

    bad = [n for n in args.noise if n not in NOISE_PRESETS]
    if bad:
        raise InvalidInputError(f"unknown noise presets {bad}; known: {list(NOISE_PRESETS)}")
    reproduce_jentoft2011(Path(args.out), progress=_progress, extra_noise=tuple(args.noise))
    print(Path(args.out) / "table.json")
    return 0


def _export(args: argparse.Namespace) -> int:
    from explorer.io.export import export_map

    path = export_map(args.map, args.format, args.out)
    print(path)
    return 0


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> Any:
        # one line, exit 2 (argparse's default prints the whole usage first)
        print(f"explorer: error: {message}", file=sys.stderr)
        raise SystemExit(2)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser (exposed for tests and docs)."""
    from sim.noise import NOISE_PRESETS

    p = _Parser(prog="explorer", description="Space-Sweeping exploration by touch.")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    r = sub.add_parser("run", help="run one exploration episode and write its files")
    r.add_argument(
        "--object",
        default="box",
        help="box[:sx,sy,sz] | cylinder[:r,h] | sphere[:r] | l_block | u_channel | "
        "PATH.obj | PATH.stl | PATH.urdf (default: box, 60 x 40 x 80 mm)",
    )
    r.add_argument(
        "--position",
        type=float,
        nargs="+",
        metavar="X",
        help="X Y [Z] of the object frame [m] (default 0.5 0; without Z the object "
        "rests on the table)",
    )
    r.add_argument("--yaw", type=float, default=0.0, help="rotation about z [rad]")
    r.add_argument("--scale", type=float, default=1.0, help="mesh/primitive scale factor")
    r.add_argument(
        "--strategy",
        default="planned",
        help="planned | scripted | grasp | random | module:Class (default: planned; grasp "
        "explores for a top-down Panda grasp and needs --budget 300)",
    )
    r.add_argument("--cost", default=None, help="cost function(s) for planning strategies")
    r.add_argument("--budget", type=float, default=60.0, help="simulated seconds (default 60)")
    r.add_argument("--resolution", type=float, default=0.001, help="voxel edge [m] (default 1 mm)")
    r.add_argument("--seed", type=int, default=0)
    r.add_argument(
        "--noise",
        choices=NOISE_PRESETS,
        default="none",
        help="sensor noise preset (paper: 0.5 deg, 0.5 mm)",
    )
    r.add_argument(
        "--friction-cone",
        default="1.0",
        metavar="MU|none",
        help="narrow each contact set to where a single contact with friction <= MU could "
        "have bent the joint the measured way (default 1.0); none: every candidate, as the "
        "paper's Algorithm 1",
    )
    r.add_argument(
        "--out", default=None, help="output folder (default runs/<object>-<strategy>-seed<N>)"
    )
    r.add_argument("--quiet", action="store_true", help="no progress bar")
    r.set_defaults(func=_run)

    g = sub.add_parser("batch", help="run a grid of episodes (resumable)")
    g.add_argument("grid", help="the grid file (TOML; see explorer.evaluation.batch)")
    g.add_argument("--out", default="batch", help="output folder (default ./batch)")
    g.add_argument("--workers", type=int, default=1, help="local worker processes")
    g.add_argument("--ray", default=None, metavar="ADDRESS", help="run on a Ray cluster")
    g.set_defaults(func=_batch)

    gr = sub.add_parser("grasps", help="parallel-jaw grasp candidates from a map")
    gr.add_argument("map", help="the map.npz (its episode.json beside it names the object)")
    gr.add_argument(
        "--out",
        default=None,
        help="folder for grasps.json and grasps.png (default: beside the map)",
    )
    gr.add_argument(
        "--try",
        dest="trial",
        action="store_true",
        help="execute the top candidates in simulation and report the success rate",
    )
    gr.add_argument("--top", type=int, default=5, help="candidates to try (default 5)")
    gr.add_argument("--seed", type=int, default=0)
    gr.add_argument("--json", action="store_true", help="print one JSON line")
    gr.set_defaults(func=_grasps)

    c = sub.add_parser("compare", help="the same objects and seeds under several strategies")
    c.add_argument(
        "--objects",
        nargs="+",
        default=["box", "cylinder", "sphere", "l_block", "u_channel"],
        help="--object forms",
    )
    c.add_argument("--strategies", nargs="+", default=["planned", "scripted", "random"])
    c.add_argument("--costs", nargs="+", default=None, help="cost specs for 'planned'")
    c.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    c.add_argument("--budget", type=float, default=60.0, help="simulated seconds per episode")
    c.add_argument("--workers", type=int, default=1)
    c.add_argument("--out", default="compare", help="output folder (default ./compare)")
    c.set_defaults(func=_compare)

    rp = sub.add_parser("reproduce", help="reproduce an experiment of the paper")
    rp.add_argument("experiment", choices=["jentoft2011"], help="the planar block/cylinder run")
    rp.add_argument("--out", default="reproduce-jentoft2011", help="output folder")
    rp.add_argument(
        "--noise",
        nargs="*",
        default=["paper"],
        help="extra rows with these noise presets (default: paper)",
    )
    rp.set_defaults(func=_reproduce)

    from explorer.io.export import FORMATS

    e = sub.add_parser("export", help="export a map.npz for other tools")
    e.add_argument("map", help="the map.npz to export")
    e.add_argument(
        "--format",
        required=True,
        choices=FORMATS,
        help="bt/ot: OctoMap; bound.*: outer bound mesh; surface.*: localized "
        "surface mesh; points.ply: Contact points with normals",
    )
    e.add_argument("--out", default=None, help="output file (default: beside the map)")
    e.set_defaults(func=_export)

    b = sub.add_parser("bench", help="run a benchmark and print one JSON line")
    b.add_argument("what", choices=BENCHMARKS)
    b.add_argument("--seed", type=int, default=0)
    b.add_argument("--planner", default="rrtstar", help="for 'planning': the OMPL planner")
    b.add_argument("--cost", default="path_length", help="for 'planning': the cost spec")
    b.set_defaults(func=_bench)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``explorer`` console script."""
    if hasattr(signal, "SIGUSR1") and sys.__stderr__ is not None:
        try:  # `kill -USR1 PID` prints every thread's stack to the real stderr
            faulthandler.register(signal.SIGUSR1, file=sys.__stderr__, all_threads=True)
        except (OSError, ValueError):  # no file descriptor behind stderr: go without
            pass
    import_pybullet_quietly()
    from planners.exceptions import CostSpecError
    from planners.exceptions import OptionsError as PlannerOptionsError
    from planners.plugins import UnknownPluginError
    from sim.exceptions import ObjectPlacementError, ObjectSpecError

    bad_input = (
        InvalidInputError,
        MapFormatError,
        ObjectSpecError,
        ObjectPlacementError,
        UnknownPluginError,
        CostSpecError,
        PlannerOptionsError,
    )

    try:
        args = build_parser().parse_args(argv)
    except SystemExit as exc:  # bad flags (2) or --help (0)
        return int(exc.code or 0)
    try:
        return int(args.func(args))
    except bad_input as exc:
        print(f"explorer: error: {exc}", file=sys.stderr)
        return 2
    except ExplorerError as exc:
        print(f"explorer: failed: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(
            "explorer: interrupted; no files were written for the unfinished run", file=sys.stderr
        )
        return 130
    except Exception as exc:  # an internal failure: say what, exit 1
        print(f"explorer: internal error: {type(exc).__name__}: {exc}", file=sys.stderr)
        return 1

