"""Episodes end to end: a strategy in the closed loop, then the ground-truth metrics and files.

:func:`run_episode` resolves the strategy (by name, ``module:Class`` or entry point,
or an instance), drives it in an :class:`explorer.runtime.episode.EpisodeRuntime`
for the budget, and only then reads the ground truth (the placed object and
pybullet's contact monitors) for the metrics: the agent never sees them.
:func:`write_outputs` writes the files DESIGN.md names (``map.npz``, ``map.png``,
``episode.json``).
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from explorer.evaluation.metrics import SOLID_METRICS, map_metrics
from explorer.evaluation.solids import Solid, placed_solid, world_mesh
from explorer.io.figures import plot_map
from explorer.io.map_io import atomic_write, save_map
from explorer.io.trajectory import TRAJECTORY_FILE, save_trajectory
from explorer.map.voxel_map import State, VoxelMap
from explorer.runtime.config import EpisodeConfig
from explorer.runtime.episode import EpisodeRuntime, drive
from explorer.runtime.strategy import Strategy
from explorer.strategies import make_strategy
from explorer.sweeping.sweeper import Sweeper

#: How many rigid collisions ``episode.json``'s ``rigid_collision_events`` lists, at most.
RIGID_EVENTS = 20
#: The file beside ``episode.json`` that holds the true object (world frame [m]).
OBJECT_MESH = "object.obj"

#: The metrics every table shows first, in this order (``explorer run``'s summary,
#: ``explorer batch``'s and ``explorer compare``'s columns).
HEADLINE_METRICS = (
    "soundness_violations",
    "rigid_collisions",
    "finger_penetration_max_mm",
    "contacts_detected",
    "contact_sets_localized",
    "contact_sets_bounding",
    "false_contacts",
    "contact_error_max_mm",
    "contact_error_mean_mm",
    "contact_error_p95_mm",
    "coverage",
    "coverage_5mm",
    "coverage_5mm_bound",
    "free_coverage",
    "map_nodes",
    "map_bytes",
    "sim_time_s",
)


@dataclass
class EpisodeResult:
    """What an episode produced."""

    config: EpisodeConfig
    map: VoxelMap
    sweeper: Sweeper
    metrics: dict[str, Any]
    object_placement: dict[str, Any]
    margin: float
    strategy: dict[str, Any]
    target: tuple[list[float], list[float]]
    trace: dict[str, NDArray[np.float64]] | None = None
    tip_margin: float = 0.0
    target_prior: dict[str, Any] | None = None

    def episode_json(self) -> dict[str, Any]:
        """The contents of ``episode.json``."""
        cfg = self.config.to_json()
        cfg["object"] = self.object_placement
        return {
            "schema": "episode/1",
            "config": cfg,
            "object": self.object_placement,
            "strategy": self.strategy,
            "target_volume": {"lo": self.target[0], "hi": self.target[1]},
            # how the target volume was made (explorer.runtime.prior): all the agent knew
            "target_prior": self.target_prior,
            # the true object, written beside by write_episode (no solid for a URDF)
            "object_mesh": None if self.object_placement.get("kind") == "urdf" else OBJECT_MESH,
            "sweeper_margin_m": self.margin,
            "sweeper_tip_margin_m": self.tip_margin,
            "metrics": self.metrics,
        }


def run_episode(
    cfg: EpisodeConfig,
    progress: Callable[[float], None] | None = None,
    record: bool = False,
    strategy: Strategy | None = None,
) -> EpisodeResult:
    """Run one closed-loop episode; ``progress`` gets the simulated time [s] now and then.

    Args:
        cfg: the episode.
        progress: called with the simulated time [s] now and then.
        record: keep the per-tick trace (``EpisodeResult.trace``).
        strategy: drive this instance (a wrapper, say) instead of making
            ``cfg.strategy`` from its name and ``cfg.strategy_options``.
    """
    wall0 = time.perf_counter()
    if strategy is None:
        strategy = make_strategy(cfg.strategy, **dict(cfg.strategy_options))
    recorder = None
    with EpisodeRuntime(cfg) as rt:
        if cfg.record is not None:
            from explorer.io.recording import EpisodeRecorder

            recorder = EpisodeRecorder(cfg.record, rt, rate=cfg.record_rate)
        try:
            loop = drive(rt, strategy, cfg.budget, progress, record, recorder)
            placed = rt.world.objects[0]
            metrics = ground_truth_metrics(rt)
        except BaseException:
            if recorder is not None:
                recorder.abort()
            raise
        vmap, sweeper, margin, tip_margin = rt.map, rt.sweeper, rt.margin, rt.tip_margin
        lo, hi = rt.target_lo, rt.target_hi
        prior = rt.prior.to_json()
    if recorder is not None:
        solid = placed_solid(dict(placed.placement))  # ground truth: for the eye only
        truth = None
        if solid is not None:
            mesh = world_mesh(solid)
            truth = (np.asarray(mesh.vertices), np.asarray(mesh.faces))
        recorder.finish(truth)
        st = recorder.stats
        metrics["record_wall_time_s"] = st["open_s"] + st["loop_s"] + st["finish_s"]
        metrics["record_loop_time_s"] = st["loop_s"]
        metrics["record_final_fixes"] = int(st["final_fixes"])
    planning = strategy.planning_times
    metrics.update(
        {
            "sim_time_s": loop.sim_time,
            "wall_time_s": time.perf_counter() - wall0,
            "loop_wall_time_s": loop.loop_wall,
            # simulated seconds per wall second of the closed loop (set-up and metrics excluded)
            "real_time_factor": loop.sim_time / loop.loop_wall if loop.loop_wall > 0 else None,
            # of the loop's wall time, what pybullet's stepping took (the loop's ceiling)
            "physics_wall_time_s": loop.physics_wall,
            "planning_time_p50_s": float(np.median(planning)) if len(planning) else None,
        }
    )
    return EpisodeResult(
        config=cfg,
        map=vmap,
        sweeper=sweeper,
        metrics=metrics,
        object_placement=dict(placed.placement),
        margin=margin,
        strategy=strategy.describe(),
        target=(lo.tolist(), hi.tolist()),
        trace=loop.trace,
        tip_margin=tip_margin,
        target_prior=prior,
    )


def ground_truth_metrics(rt: EpisodeRuntime) -> dict[str, Any]:
    """Ground-truth metrics of ``rt``'s map now, with the sweeper's counts (never for the agent)."""
    placed = rt.world.objects[0]
    out: dict[str, Any] = {}
    if placed.shape is not None:
        out.update(map_metrics(rt.map, Solid(placed.shape, placed.pose, placed.name)))
    else:
        out.update(dict.fromkeys(SOLID_METRICS))  # no ground-truth solid for a URDF
        out.update({"contact_voxels": int(rt.map.counts()[State.CONTACT]),
                    "map_nodes": rt.map.node_count(), "map_bytes": rt.map.nbytes})
    out.update(rt.sweeper.stats())
    out["rigid_collisions"] = rt.world.rigid_collision_count
    # which link met what, when (the first RIGID_EVENTS of them): what a user debugs from
    out["rigid_collision_events"] = [
        {"t_s": round(c.t, 4), "link": c.link, "other": c.other, "depth_mm": 1000.0 * c.depth}
        for c in rt.world.rigid_collisions[:RIGID_EVENTS]
    ]
    # deepest the distal link sank into an object within its joint limits (ground
    # truth); past the sweeper's margin, its Empty voxels can be unsound
    out["finger_penetration_max_mm"] = 1000.0 * rt.world.max_sensing_penetration
    # the same into the simulator's collision surface (the object's skin: sim.objects)
    out["finger_sinking_max_mm"] = 1000.0 * rt.world.max_sensing_sinking
    return out


def write_episode(result: EpisodeResult, out: Path) -> dict[str, Path]:
    """Write ``object.obj`` and then ``episode.json``, which names it; returns the paths.

    ``object.obj`` is the true object as placed (world frame [m], see
    :func:`~explorer.evaluation.solids.world_mesh`), for tools outside this project to
    evaluate the map against; a URDF object has none (``"object_mesh": null``).
    """
    out.mkdir(parents=True, exist_ok=True)
    doc = result.episode_json()
    files = {}
    if doc["object_mesh"] is not None:
        solid = placed_solid(result.object_placement)
        assert solid is not None  # every kind but "urdf" has one
        obj = str(world_mesh(solid).export(file_type="obj")).encode()
        atomic_write(out / OBJECT_MESH, lambda f: f.write(obj))
        files["object"] = out / OBJECT_MESH
    text = json.dumps(doc, indent=2, sort_keys=True) + "\n"
    atomic_write(out / "episode.json", lambda f: f.write(text.encode()))
    files["episode"] = out / "episode.json"
    return files


def write_outputs(result: EpisodeResult, out: Path, figure: bool = True) -> dict[str, Path]:
    """Write ``map.npz``, ``map.png`` (unless not ``figure``), ``object.obj``, ``episode.json``.

    And ``trajectory.npz`` when the episode kept its per-tick trace (``run_episode``'s
    ``record``; ``explorer run`` does), which ``explorer replay`` reads.
    """
    out.mkdir(parents=True, exist_ok=True)
    files = {"map": save_map(out / "map.npz", result.map, result.sweeper.sets)}
    if result.trace is not None:
        files["trajectory"] = save_trajectory(out / TRAJECTORY_FILE, result.trace)
    if figure:
        files["figure"] = plot_map(
            result.map, result.sweeper.sets, out / "map.png", title=_title(result)
        )
    files.update(write_episode(result, out))
    return files


def _title(result: EpisodeResult) -> str:
    m = result.metrics
    err = m.get("contact_error_max_mm")
    err_s = "n/a" if err is None else f"{err:.2f} mm"
    return (
        f"{result.object_placement.get('kind')} - {result.config.strategy} - "
        f"{m['sim_time_s']:.0f} s: {m['contact_sets_localized']} localized contacts, "
        f"{m.get('contact_sets_bounding', 0)} bounding, max error {err_s}"
    )
