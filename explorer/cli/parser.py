"""The ``explorer`` argument parser: one sub-parser per command (:mod:`.commands` runs them)."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from explorer.cli import commands


def one_line(text: str) -> str:
    """``text`` on one line: newlines and other control characters escaped."""
    return "".join(
        c if c.isprintable() or c == " " else repr(c)[1:-1] if c in "\n\r\t" else f"\\x{ord(c):02x}"
        for c in text
    )


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> Any:
        # one line, exit 2 (argparse's default prints the whole usage first); an argument
        # with a line break in it is shown escaped, not split
        print(f"explorer: error: {one_line(message)}", file=sys.stderr)
        raise SystemExit(2)


Sub = Any  # argparse's sub-parser action has no public type


def _run(sub: Sub) -> None:
    from sim.noise import NOISE_PRESETS

    r = sub.add_parser("run", help="run one exploration episode and write its files")
    r.add_argument("--object", default="box", help="box[:sx,sy,sz] | cylinder[:r,h] | sphere[:r] "
                   "| l_block | u_channel | gen:FAMILY:SEED | PATH.obj | PATH.stl | PATH.urdf "
                   "(default: box, 60 x 40 x 80 mm; FAMILY: superquadric, polyhedron, "
                   "extrusion, union, overhang; seeds 100-103 are the test set)")
    r.add_argument("--position", type=float, nargs="+", metavar="X", help="X Y [Z] of the object "
                   "frame [m] (default 0.5 0; without Z the object rests on the table)")
    r.add_argument("--yaw", type=float, default=None, help="rotation about z [rad] (default 0; "
                   "a generated object's own)")
    r.add_argument("--scale", type=float, default=1.0, help="mesh/primitive scale factor")
    r.add_argument("--strategy", default="planned", help="planned | scripted | grasp | "
                   "random_probes | random | module:Class (default: planned; grasp explores "
                   "for a top-down Panda grasp and needs --budget 300)")
    r.add_argument("--cost", default=None, help="cost function(s) for planning strategies")
    r.add_argument("--option", action="append", default=[], metavar="KEY=VALUE",
                   help="a strategy option (repeatable; VALUE is JSON, or else a string), "
                   "e.g. --option stroke=0.12 --option side_levels=[0.25]")
    r.add_argument("--budget", type=float, default=60.0, help="simulated seconds (default 60)")
    r.add_argument("--resolution", type=float, default=0.001, help="voxel edge [m] (default 1 mm)")
    r.add_argument("--seed", type=int, default=0)
    r.add_argument("--noise", choices=NOISE_PRESETS, default="none",
                   help="sensor noise preset (paper: 0.5 deg, 0.5 mm)")
    r.add_argument("--friction-cone", default="1.0", metavar="MU|none", help="narrow each contact "
                   "set to where a single contact with friction <= MU could have bent the joint "
                   "the measured way (default 1.0); none: every candidate, as the paper's "
                   "Algorithm 1")
    r.add_argument("--target", type=float, nargs=6, metavar=("X0", "Y0", "Z0", "X1", "Y1", "Z1"),
                   help="the target volume [m], a box that holds the object (default: the "
                   "object's box grown on each side by 10-40 mm drawn from the seed, as a "
                   "camera would give it)")
    r.add_argument("--contact-radius", default=None, metavar="VOXELS|none",
                   help="a contact set localizes once one of its voxels lies within this many "
                   "voxels of all the others, and only such voxels become Contact (default "
                   "1.5: the contact error is then at most 1.87 voxels); none: the paper's "
                   "40 mm span, whose Contact voxels may be patches up to the span off the "
                   "object")
    r.add_argument("--object-skin", type=float, default=None, metavar="M",
                   help="how far [m] the simulated object collides outside its true solid "
                   "(default 0.0001: a skin that takes the solver's sinking; 0: as it is)")
    r.add_argument("--out", default=None,
                   help="output folder (default runs/<object>-<strategy>-seed<N>)")
    r.add_argument("--record", nargs="?", const="", default=None, metavar="PATH.rrd",
                   help="also write a Rerun recording of the episode (the arm, the finger, its "
                   "contacts and the map as it grows), to PATH.rrd or, without one, to "
                   "episode.rrd in the --out folder; needs the viz extra: pip install "
                   "'space-sweeping-explorer[viz]'")
    r.add_argument("--record-rate", type=float, default=10.0, metavar="HZ",
                   help="how often (per simulated second) the recording logs the link poses "
                   "and the map's changes (default 10; the deflection goes every tick)")
    r.add_argument("--quiet", action="store_true", help="no progress bar")
    r.set_defaults(func=commands.run)


def _replay(sub: Sub) -> None:
    rp = sub.add_parser("replay", help="write the Rerun recording of an episode folder after "
                        "the fact (from its trajectory.npz, map.npz and episode.json)")
    rp.add_argument("episode", metavar="EPISODE_DIR", help="the folder explorer run wrote")
    rp.add_argument("--out", default=None, metavar="PATH.rrd",
                    help="the recording (default EPISODE_DIR/replay.rrd, beside any "
                    "episode.rrd that explorer run --record wrote)")
    rp.set_defaults(func=commands.replay)


def _many_episodes(p: argparse.ArgumentParser, out: str) -> None:
    """The options of commands that run many episodes: output folder and worker processes."""
    p.add_argument("--out", default=out, help=f"output folder (default ./{out})")
    p.add_argument("--workers", type=int, default=1, help="local worker processes")


def _batch(sub: Sub) -> None:
    g = sub.add_parser("batch", help="run a grid of episodes (resumable)")
    g.add_argument("grid", help="the grid file (TOML; see explorer.evaluation.batch)")
    _many_episodes(g, "batch")
    g.add_argument("--ray", default=None, metavar="ADDRESS", help="run on a Ray cluster")
    g.set_defaults(func=commands.batch)


def _grasps(sub: Sub) -> None:
    gr = sub.add_parser("grasps", help="parallel-jaw grasp candidates from a map")
    gr.add_argument("map", help="the map.npz (its episode.json beside it names the object)")
    gr.add_argument("--out", default=None,
                    help="folder for grasps.json and grasps.png (default: beside the map)")
    gr.add_argument("--try", dest="trial", action="store_true",
                    help="execute the top candidates in simulation and report the success rate")
    gr.add_argument("--top", type=int, default=5, help="candidates to try (default 5)")
    gr.add_argument("--seed", type=int, default=0)
    gr.add_argument("--json", action="store_true", help="print one JSON line")
    gr.set_defaults(func=commands.grasps)


def _compare(sub: Sub) -> None:
    c = sub.add_parser("compare", help="the same objects and seeds under several strategies")
    c.add_argument("--objects", nargs="+", help="--object forms; gen:test is the 20 generated "
                   "test objects",
                   default=["box", "cylinder", "sphere", "l_block", "u_channel"])
    c.add_argument("--strategies", nargs="+", default=["planned", "scripted", "random_probes"])
    c.add_argument("--costs", nargs="+", default=None, help="cost specs for 'planned'")
    c.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    c.add_argument("--budget", type=float, default=60.0, help="simulated seconds per episode")
    c.add_argument("--noise", nargs="+", default=["none"], metavar="PRESET",
                   help="sensor noise presets, each a set of rows labelled @PRESET "
                   "(default: none)")
    c.add_argument("--from-csv", nargs="+", default=None, metavar="CSV",
                   help="run nothing: join the compare.csv tables of earlier runs (parts of "
                   "one grid run on several machines or days) into --out's table")
    _many_episodes(c, "compare")
    c.set_defaults(func=commands.compare)


def _reproduce(sub: Sub) -> None:
    rp = sub.add_parser("reproduce", help="reproduce an experiment of the paper")
    rp.add_argument("experiment", choices=["jentoft2011"], help="the planar block/cylinder run")
    rp.add_argument("--out", default="reproduce-jentoft2011", help="output folder")
    rp.add_argument("--noise", nargs="*", default=["paper"],
                    help="extra rows with these noise presets (default: paper)")
    rp.set_defaults(func=commands.reproduce)


def _export(sub: Sub) -> None:
    from explorer.io.export import FORMATS

    e = sub.add_parser("export", help="export a map.npz for other tools")
    e.add_argument("map", help="the map.npz to export")
    e.add_argument("--format", required=True, choices=FORMATS, help="bt/ot: OctoMap; bound.*: "
                   "outer bound mesh; surface.*: localized surface mesh; points.ply: Contact "
                   "points with normals")
    e.add_argument("--out", default=None, help="output file (default: beside the map)")
    e.set_defaults(func=commands.export)


def _bench(sub: Sub) -> None:
    b = sub.add_parser("bench", help="run a benchmark and print one JSON line; 'all': every "
                       "benchmark in one snapshot; 'compare': a snapshot's ratios to a baseline")
    b.add_argument("what", choices=commands.BENCHMARKS)
    b.add_argument("snapshot", nargs="?", default=None,
                   help="for 'compare': the snapshot (explorer bench all --out) to compare")
    b.add_argument("--baseline", default=None,
                   help="for 'compare': the baseline snapshot (default: "
                   "notebooks/results/bench/baseline.json)")
    b.add_argument("--quick", action="store_true",
                   help="for 'all': the short versions (sweep, sim, episodes of 10 s; "
                   "what CI reports)")
    b.add_argument("--out", default=None, help="for 'all': also write the snapshot to this file")
    b.add_argument("--seed", type=int, default=0)
    b.add_argument("--planner", default="rrtstar", help="for 'planning': the OMPL planner")
    b.add_argument("--cost", default="path_length", help="for 'planning': the cost spec")
    b.add_argument("--strategy", default="planned",
                   help="for 'episode': the strategy (default: planned, explorer run's)")
    b.add_argument("--record", action="store_true",
                   help="for 'episode': also run it with a Rerun recording and report what "
                   "recording costs (needs the viz extra)")
    b.set_defaults(func=commands.bench)


DEBUG_HELP = "on an internal failure, print the traceback; let warnings and banners through"


def build_parser() -> argparse.ArgumentParser:
    """The argument parser (exposed for tests and docs)."""
    p = _Parser(prog="explorer", description="Space-Sweeping exploration by touch.")
    p.add_argument("--debug", action="store_true", help=DEBUG_HELP)
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for add in (_run, _replay, _batch, _grasps, _compare, _reproduce, _export, _bench):
        add(sub)
    for sp in sub.choices.values():
        sp.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                        help=DEBUG_HELP)
    return p
