"""Benchmarks behind ``explorer bench ...``; each returns one JSON-ready dict.

- :func:`bench_sweep` — the standard link update: 1 mm voxels, a 20 x 20 x 60 mm
  box link at random poses in a 200 mm target volume whose map already holds
  earlier updates. Our sparse map, a plain vectorised numpy implementation on a
  dense grid, and octomap-python's ``OcTree.updateNodes(points, False)`` are
  timed in the same run on the same poses. OctoMap is given the voxel centres
  ready-made: only ``updateNodes`` is timed, which favours OctoMap.
- :func:`bench_memory` — the bytes held after sweeping the standard link along a
  2 m path through a 1 m^3 target at 1 mm, against an OctoMap fed the same
  voxels (its ``memoryUsage()``).
"""

from __future__ import annotations

import os
import platform
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from explorer.map.kernels_ref import DenseReferenceMap, inside_voxels
from explorer.map.link_voxels import LinkVoxelizer
from explorer.map.voxel_map import State, VoxelMap
from robots.poses import make_pose, random_rotation, rotation_about
from robots.shapes import Box

STANDARD_LINK = Box((0.02, 0.02, 0.06))


def _octree(resolution: float) -> Any:
    import octomap

    return octomap.OcTree(resolution)


def _timed(fn: Callable[[], object]) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def bench_sweep(
    updates: int = 2000,
    warmup: int = 1000,
    numpy_updates: int = 200,
    octomap_updates: int = 50,
    seed: int = 0,
    progress: Callable[[str], None] | None = None,
    repeats: int = 5,
) -> dict[str, Any]:
    """Time one link update in our map, in numpy on a dense grid, and in OctoMap.

    Each of the three is timed ``repeats`` times over the same poses (ours on a
    fresh copy of the warmed map each time) and reported by its median: on a
    shared machine one pass can be 50 % slower than the next.
    """
    say = progress or (lambda _msg: None)
    rng = np.random.default_rng(seed)
    res, side = 0.001, 0.2
    link = LinkVoxelizer(STANDARD_LINK, res, margin=0.0)
    vmap = VoxelMap.from_bounds([0, 0, 0], [side, side, side], res)
    n_total = warmup + updates
    poses = [
        make_pose(random_rotation(rng), rng.uniform(0.03, side - 0.03, 3)) for _ in range(n_total)
    ]
    say("compiling and warming the sweep kernel")
    vmap.copy().sweep(link, poses[0])
    for T in poses[:warmup]:
        vmap.sweep(link, T)
    timed = poses[warmup:]
    say(f"timing {updates} updates of the sparse map, {repeats} times")
    def one_pass() -> float:
        fresh = vmap.copy()
        return _timed(lambda: [fresh.sweep(link, T) for T in timed]) / updates

    runs = [one_pass() for _ in range(repeats)]
    ours = float(np.median(runs))

    say(f"timing {numpy_updates} updates of the numpy reference")
    ref = DenseReferenceMap(vmap.grid)
    for T in poses[: min(warmup, 100)]:
        ref.sweep(link, T)
    numpy_s = float(np.median([
        _timed(lambda: [ref.sweep(link, T) for T in timed[:numpy_updates]]) / numpy_updates
        for _ in range(min(repeats, 3))
    ]))

    voxel_sets = [inside_voxels(vmap.grid, link, T) for T in timed[:octomap_updates]]
    counts = [len(v) for v in voxel_sets]
    say(f"timing {octomap_updates} OctoMap updateNodes calls")
    tree = _octree(res)
    for T in poses[: min(warmup, 50)]:
        tree.updateNodes(vmap.grid.centers(inside_voxels(vmap.grid, link, T)), False)
    points = [vmap.grid.centers(v) for v in voxel_sets]
    octo_s = float(np.median([
        _timed(lambda: [tree.updateNodes(p, False) for p in points]) / octomap_updates
        for _ in range(min(repeats, 3))
    ]))

    # the same poses applied to a fresh sparse map and the dense reference must agree
    check = VoxelMap(vmap.grid)
    dense = DenseReferenceMap(vmap.grid)
    for T in poses[:200]:
        check.sweep(link, T)
        dense.sweep(link, T)
    agree = bool(np.array_equal(check.dense(), dense.states))
    return {
        "benchmark": "sweep",
        "us_per_link_update": ours * 1e6,
        "us_per_link_update_runs": [r * 1e6 for r in runs],
        "octomap_us_per_link_update": octo_s * 1e6,
        "numpy_us_per_link_update": numpy_s * 1e6,
        "speedup_vs_octomap": octo_s / ours,
        "speedup_vs_numpy": numpy_s / ours,
        "voxels_per_update": float(np.mean(counts)),
        "updates": updates,
        "repeats": repeats,
        "statistic": "median of repeats",
        "warmup_updates": warmup,
        "target_side_m": side,
        "resolution_m": res,
        "link_size_m": list(STANDARD_LINK.size),
        "margin_m": 0.0,
        "map_bytes_after": vmap.nbytes,
        "agrees_with_numpy_reference": agree,
        "octomap_timing": "updateNodes only, voxel centres precomputed",
        "seed": seed,
        "python": platform.python_version(),
    }


def memory_path(length: float = 2.0, step: float = 0.002) -> list[NDArray[np.float64]]:
    """Poses of the standard link along a smooth ``length`` [m] curve in the unit cube.

    The curve is a space Lissajous figure scaled to its arc length; the link moves
    sideways (its long axis across the direction of motion, as in stroking) and
    rolls slowly about the direction of motion.
    """
    s = np.linspace(0.0, 1.0, 20001)
    curve = np.stack(
        [
            0.5 + 0.35 * np.sin(2 * np.pi * s),
            0.5 + 0.35 * np.sin(4 * np.pi * s + 0.5),
            0.5 + 0.35 * np.sin(2 * np.pi * s + 1.3),
        ],
        axis=1,
    )
    seg = np.linalg.norm(np.diff(curve, axis=0), axis=1)
    arc = np.concatenate([[0.0], np.cumsum(seg)])
    # use the first `length` metres of the (longer) closed curve
    stations = np.arange(0.0, min(length, arc[-1]), step)
    poses = []
    for d in stations:
        i = int(np.searchsorted(arc, d))
        i = min(max(i, 1), len(curve) - 1)
        tangent = curve[i] - curve[i - 1]
        tangent /= np.linalg.norm(tangent)
        side = np.cross(tangent, [0.0, 0.0, 1.0])
        if np.linalg.norm(side) < 1e-6:
            side = np.cross(tangent, [1.0, 0.0, 0.0])
        side /= np.linalg.norm(side)
        up = np.cross(side, tangent)
        R = np.stack([tangent, up, side], axis=1)  # link z (long axis) across the motion
        R = rotation_about(tangent, 0.5 * np.sin(d * 3.0)) @ R
        poses.append(make_pose(R, curve[i]))
    return poses


def bench_memory(
    length: float = 2.0, step: float = 0.002, progress: Callable[[str], None] | None = None
) -> dict[str, Any]:
    """Bytes of our map and of an OctoMap after the same 2 m sweep at 1 mm."""
    say = progress or (lambda _msg: None)
    res = 0.001
    link = LinkVoxelizer(STANDARD_LINK, res, margin=0.0)
    vmap = VoxelMap.from_bounds([0, 0, 0], [1.0, 1.0, 1.0], res)
    poses = memory_path(length, step)
    say(f"sweeping {len(poses)} poses through the sparse map")
    t_ours = _timed(lambda: [vmap.sweep(link, T) for T in poses])
    tree = _octree(res)
    say(f"feeding the same {len(poses)} poses to OctoMap (this takes a while)")
    t0 = time.perf_counter()
    for T in poses:
        tree.updateNodes(vmap.grid.centers(inside_voxels(vmap.grid, link, T)), False)
    t_octo = time.perf_counter() - t0
    counts = vmap.counts()
    return {
        "benchmark": "memory",
        "map_bytes": vmap.nbytes,
        "octomap_bytes": int(tree.memoryUsage()),
        "ratio_to_octomap": vmap.nbytes / float(tree.memoryUsage()),
        "dense_bytes": int(np.prod(vmap.grid.shape)),
        "empty_voxels": counts[State.EMPTY],
        "leaf_blocks": vmap.leaf_blocks,
        "map_nodes": vmap.node_count(),
        "octomap_leaves": int(tree.getNumLeafNodes()),
        "path_length_m": float(step * len(poses)),
        "updates": len(poses),
        "step_m": step,
        "resolution_m": res,
        "target_m3": 1.0,
        "sweep_s": t_ours,
        "octomap_s": t_octo,
    }


def bench_episode(
    seed: int = 0, budget: float = 30.0, progress: Callable[[str], None] | None = None,
    strategy: str = "planned", record: bool = False,
) -> dict[str, Any]:
    """Real-time factor of a default episode of ``strategy`` (the whole closed loop).

    The default is ``explorer run``'s strategy (``planned``), whose OMPL queries count in
    the loop's wall time; ``planning_time_p50_s`` is their median. ``physics_ceiling_rtf``
    is the simulated time over the wall time inside pybullet's ``stepSimulation`` (no
    loop on this machine can be faster), ``own_work_s_per_sim_s`` the rest of the loop's
    wall time per simulated second. With ``record``, the
    same episode runs again with a Rerun recording (into a temporary folder), and the
    figures say what recording cost: its real-time factor, the recorder's own time in the
    loop and in all, and the loss of real-time factor (``record_cost``, a fraction, from
    the medians of three interleaved runs of each).
    """
    from explorer.evaluation.episodes import run_episode
    from explorer.runtime.config import EpisodeConfig

    say = progress or (lambda _msg: None)
    cfg = EpisodeConfig(strategy=strategy, budget=budget, seed=seed)
    say("warming up (kernel compilation, URDF generation)")
    run_episode(EpisodeConfig(strategy=strategy, budget=1.0, seed=seed))
    say(f"running a {budget:.0f} s {strategy} episode on the default box")
    result = run_episode(cfg)
    m = result.metrics
    return {
        "benchmark": "episode",
        "real_time_factor": m["real_time_factor"],
        "real_time_factor_with_setup": m["sim_time_s"] / m["wall_time_s"],
        "sim_time_s": m["sim_time_s"],
        "loop_wall_time_s": m["loop_wall_time_s"],
        "wall_time_s": m["wall_time_s"],
        "planning_time_p50_s": m["planning_time_p50_s"],
        # pybullet's stepping alone: the ceiling of the loop's real-time factor here,
        # and what our own work (sensing, mapping, deciding) costs per simulated second
        "physics_wall_time_s": m["physics_wall_time_s"],
        "physics_ceiling_rtf": (m["sim_time_s"] / m["physics_wall_time_s"]
                                if m["physics_wall_time_s"] > 0 else None),
        "own_work_s_per_sim_s": (m["loop_wall_time_s"] - m["physics_wall_time_s"])
        / m["sim_time_s"],
        "strategy": strategy,
        "object": result.object_placement,
        "contacts_detected": m["contacts_detected"],
        "seed": seed,
        "python": platform.python_version(),
    } | (_bench_record(cfg, m, say) if record else {})


def _bench_record(cfg: Any, plain: dict[str, Any], say: Callable[[str], None],
                  repeats: int = 3) -> dict[str, Any]:
    """``cfg`` again, with a recording and without, alternately: what recording cost.

    The machine's speed drifts between runs by more than recording costs, so each mode
    runs ``repeats`` times, interleaved (``plain`` is the first run without), and the
    medians are compared.
    """
    import dataclasses
    import tempfile

    from explorer.evaluation.episodes import run_episode

    rtf_plain, rtf_rec, loop_frac, rec_wall, size = [plain["real_time_factor"]], [], [], [], 0
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(repeats):
            say(f"with a Rerun recording ({k + 1} of {repeats})")
            m = run_episode(dataclasses.replace(cfg, record=f"{tmp}/episode.rrd")).metrics
            rtf_rec.append(m["real_time_factor"])
            loop_frac.append(m["record_loop_time_s"] / m["loop_wall_time_s"])
            rec_wall.append(m["record_wall_time_s"])
            size = Path(f"{tmp}/episode.rrd").stat().st_size
            if k + 1 < repeats:
                say(f"without ({k + 2} of {repeats})")
                rtf_plain.append(run_episode(cfg).metrics["real_time_factor"])
    plain_rtf, rec_rtf = float(np.median(rtf_plain)), float(np.median(rtf_rec))
    return {
        "repeats": repeats,
        "real_time_factor_plain_median": plain_rtf,
        "real_time_factor_recorded_median": rec_rtf,
        "record_cost": 1.0 - rec_rtf / plain_rtf,
        "record_loop_fraction": float(np.median(loop_frac)),
        "record_wall_time_s": float(np.median(rec_wall)),
        "record_bytes": size,
    }


def bench_batch(
    seed: int = 0,
    episodes: int = 8,
    budget: float = 20.0,
    progress: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """Episodes per hour with 1 and with 2 worker processes on the same grid."""
    import tempfile

    from explorer.evaluation.batch import Task, run_batch

    say = progress or (lambda _msg: None)
    objects = ["box", "cylinder", "sphere", "l_block"]
    tasks = [
        Task(objects[i % len(objects)], "random", "", seed + i, "none", budget, 0.001)
        for i in range(episodes)
    ]
    rates = {}
    for workers in (1, 2):
        with tempfile.TemporaryDirectory() as out:
            say(f"{episodes} episodes of {budget:.0f} s with {workers} worker(s)")
            t0 = time.perf_counter()
            rows = run_batch(tasks, out, workers=workers, pool=True)
            wall = time.perf_counter() - t0
            failed = [r for r in rows if r["status"] != "ok"]
            if failed:
                raise RuntimeError(f"benchmark episode failed: {failed[0]['error']}")
            rates[workers] = episodes / wall * 3600.0
    return {
        "benchmark": "batch",
        "episodes_per_hour_1": rates[1],
        "episodes_per_hour_2": rates[2],
        "speedup": rates[2] / rates[1],
        "episodes": episodes,
        "budget_s": budget,
        "strategy": "random",
        "cores": os.cpu_count(),
        "seed": seed,
    }
