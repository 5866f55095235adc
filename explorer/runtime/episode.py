"""Closed-loop exploration episodes (DESIGN.md, "One control tick").

Each tick: simulator observation -> Pinocchio link poses -> contact detector ->
sweeper -> strategy -> arm command. Ground truth (the object's placement and
pybullet's contacts) is read only after the loop, for the metrics.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from explorer.evaluation.metrics import Solid, map_metrics
from explorer.exceptions import InvalidInputError
from explorer.map.voxel_map import VoxelMap
from explorer.strategies import make_strategy
from explorer.strategies.base import DONE, StrategyContext, Tick
from explorer.sweeping.contact_model import FrictionCone, TorqueReading, finger_torque
from explorer.sweeping.detector import ContactDetector, DetectorOptions
from explorer.sweeping.sweeper import Sweeper, SweeperOptions
from robots.kinematics import FingerArmKinematics
from robots.poses import invert
from sim.noise import NoiseModel, worst_case_link_error
from sim.world import Observation, World, WorldOptions

#: How far [m] pybullet lets a finger link sink into an object it presses on so that
#: the compliant joint bends (measured: 0.06 mm; see sim's tests). A contact force
#: whose line passes near the joint bends it too little to be sensed, and the link
#: then sinks deeper (measured with the shipped strategies: 0.66 mm on the L-block,
#: 1.8 mm on the U-channel's rim, 1.1 mm on a 25 mm sphere, where it left 4 unsound
#: voxels); ``finger_penetration_max_mm`` in the metrics reports it.
PENETRATION_BOUND = 0.0002
#: How far [m] the distal link's tip has sunk unsensed into an object, at most, with the
#: shipped strategies (measured 1.84 mm on the U-channel's rim, 60 s ``scripted``).
BLIND_SINKING_BOUND = 0.0019
#: Stretch [s] over which a held contact's motion is checked (the motion test of
#: :mod:`explorer.sweeping.contact_model`): short enough that a sliding contact's point of
#: the finger moves little along the surface's curve, long enough to see motion.
STEADY_WINDOW = 0.05
#: Numerical slack [m] of the motion test.
MOTION_SLACK = 0.0001


@dataclass(frozen=True)
class EpisodeConfig:
    """Everything that defines an episode (written to ``episode.json``).

    Attributes:
        object: the object spec in DESIGN.md's form (``kind``, dimensions,
            ``position``, ``yaw``, ``scale``, ``path``).
        strategy: registered strategy name or ``module:Class``.
        strategy_options: keyword options for the strategy.
        budget: simulated time [s] of the episode.
        resolution: voxel edge [m].
        seed: seed of everything random (noise, strategy).
        noise: sensor noise preset name (``none``, ``paper``, ``paper15``).
        target_margin: the target volume is the object's bounding box grown by this [m]
            (the stand-in for the vision system), cut at the table top.
        target: explicit target volume ``[[x0, y0, z0], [x1, y1, z1]]`` [m], or None.
        margin: sweeper safety margin [m]; None derives it from the noise bound
            and the simulator's penetration bound.
        span_threshold: contact-set extent classified as localized [m].
        tip_margin: extra sweeper margin [m] at the distal link's tip while no
            contact is detected (:class:`explorer.sweeping.sweeper.SweeperOptions`), against
            the unsensed sinking of a force through the compliant joint; None:
            what :data:`BLIND_SINKING_BOUND` needs beyond ``margin`` and the half
            voxel by which a voxel centre must lie inside the object to count
            (1.2 mm at 1 mm voxels without noise).
        contact_threshold_deg: deflection that means contact [deg].
        friction_cone: largest finger-object friction coefficient assumed by the
            single-contact tests that narrow each new contact set by the direction
            the joint bends and by how the finger moved while the contact held
            (:mod:`explorer.sweeping.contact_model`); None opens sets with every candidate,
            as the paper's Algorithm 1.
    """

    object: Mapping[str, Any] = field(
        default_factory=lambda: {"kind": "box", "size": [0.06, 0.04, 0.08]}
    )
    strategy: str = "scripted"
    strategy_options: Mapping[str, Any] = field(default_factory=dict)
    budget: float = 60.0
    resolution: float = 0.001
    seed: int = 0
    noise: str = "none"
    target_margin: float = 0.04
    target: tuple[tuple[float, ...], tuple[float, ...]] | None = None
    margin: float | None = None
    span_threshold: float = 0.040
    tip_margin: float | None = None
    contact_threshold_deg: float = 15.0
    friction_cone: float | None = 1.0

    def __post_init__(self) -> None:
        f = self.friction_cone
        if f is not None and not (isinstance(f, int | float) and np.isfinite(f) and f >= 0):
            raise InvalidInputError(
                f"friction_cone must be a friction coefficient >= 0 or None, got {f!r}"
            )
        if not (np.isfinite(self.budget) and self.budget > 0):
            raise InvalidInputError(
                f"budget must be a positive number of seconds, got {self.budget!r}"
            )
        if not (np.isfinite(self.resolution) and self.resolution > 0):
            raise InvalidInputError(
                f"resolution must be a positive length [m], got {self.resolution!r}"
            )
        if self.resolution < 0.0002:
            raise InvalidInputError(f"resolution {self.resolution} m is finer than 0.2 mm")

    def to_json(self) -> dict[str, Any]:
        """JSON-ready form."""
        d = asdict(self)
        d["object"] = dict(self.object)
        d["strategy_options"] = dict(self.strategy_options)
        return d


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
            "sweeper_margin_m": self.margin,
            "sweeper_tip_margin_m": self.tip_margin,
            "metrics": self.metrics,
        }


def sweeper_margin(noise: NoiseModel, kin: FingerArmKinematics, links: list[str]) -> float:
    """Margin [m] that covers the worst-case link error of ``noise`` plus penetration."""
    bounds = worst_case_link_error(noise, kin)
    return float(max(bounds.get(n, 0.0) for n in links) + PENETRATION_BOUND)


def _target_box(world: World, cfg: EpisodeConfig) -> tuple[NDArray, NDArray]:
    if cfg.target is not None:
        lo, hi = (np.asarray(v, dtype=np.float64) for v in cfg.target)
        return lo, hi
    import pybullet as pb

    lo_b, hi_b = pb.getAABB(world.objects[0].body, physicsClientId=world._cid)
    lo = np.asarray(lo_b) - cfg.target_margin
    hi = np.asarray(hi_b) + cfg.target_margin
    lo[2] = max(lo[2], 0.0)
    return lo, hi


class EpisodeRuntime:
    """The world, kinematics, map, sweeper and detector of one episode, and its tick.

    :func:`run_episode` drives it with a strategy; the Gymnasium environment
    (:mod:`explorer.runtime.gym_env`) drives it with actions. Close it (or use it as a
    context manager) to release the simulator.
    """

    def __init__(self, cfg: EpisodeConfig) -> None:
        self.config = cfg
        self.noise = NoiseModel.from_name(cfg.noise)
        self.options = WorldOptions(noise=self.noise)
        self.world = World([dict(cfg.object)], self.options, seed=cfg.seed)
        try:
            world = self.world
            self.kinematics = FingerArmKinematics(world.spec)
            links = dict(world.spec.shapes)
            sensing = list(world.spec.SENSING_LINKS)
            self.margin = (
                cfg.margin
                if cfg.margin is not None
                else sweeper_margin(self.noise, self.kinematics, list(links))
            )
            self.tip_margin = (
                cfg.tip_margin
                if cfg.tip_margin is not None
                else max(0.0, BLIND_SINKING_BOUND - self.margin - 0.5 * cfg.resolution)
            )
            self.target_lo, self.target_hi = _target_box(world, cfg)
            threshold = float(np.deg2rad(cfg.contact_threshold_deg))
            self.map = VoxelMap.from_bounds(self.target_lo, self.target_hi, cfg.resolution)
            self.sweeper = Sweeper(
                self.map,
                links,
                sensing,
                SweeperOptions(
                    margin=self.margin,
                    span_threshold=cfg.span_threshold,
                    tip_margin=self.tip_margin,
                    contact_model=(
                        None if cfg.friction_cone is None else FrictionCone(cfg.friction_cone)
                    ),
                ),
            )
            spec = world.spec
            self._distal_shape_pose = spec.shape_poses[spec.DISTAL]
            # the distal link's recent poses and deflections, for the motion test
            self._recent: deque[tuple[NDArray[np.float64], float]] = deque(
                maxlen=max(2, round(STEADY_WINDOW / self.options.time_step)) + 1
            )
            self._steady_level = 0.5 * threshold
            self._motion_tolerance = (
                2.0 * worst_case_link_error(self.noise, self.kinematics)[spec.DISTAL]
                + PENETRATION_BOUND
                + MOTION_SLACK
            )
            self.detector = ContactDetector(
                DetectorOptions(threshold=threshold, release=min(np.deg2rad(12.0), threshold))
            )
            self.context = StrategyContext(
                kinematics=self.kinematics,
                finger=world.spec,
                target_lo=self.target_lo,
                target_hi=self.target_hi,
                q_lower=world.arm_lower.copy(),
                q_upper=world.arm_upper.copy(),
                time_step=self.options.time_step,
                max_joint_velocity=0.3,
                rng=np.random.default_rng(cfg.seed),
            )
            self.first = world.reset(cfg.seed)
        except BaseException:
            self.world.close()
            raise

    def tick(self, command: Any = None) -> Tick:
        """One control tick: step the simulator, then kinematics, detector and sweeper."""
        obs = self.world.step(command)
        poses = self.kinematics.link_poses(obs.q_arm, obs.finger_angles)
        contact = self.detector.update(obs.finger_angles, obs.t)
        torque = None
        if self.config.friction_cone is not None:
            torque = self._torque_reading(obs, poses, contact)
        update = self.sweeper.update(poses, contact, obs.t, torque)
        return Tick(obs, contact, update, self.world.path_done)

    def _torque_reading(
        self, obs: Observation, poses: Mapping[str, NDArray[np.float64]], contact: bool
    ) -> TorqueReading | None:
        """Record the distal link's pose and deflection; in contact, the torque reading.

        The reading carries the pose of ``STEADY_WINDOW`` ago (for the motion test)
        when the deflection stayed above half the threshold all that while.
        """
        spec = self.world.spec
        T_now = poses[spec.DISTAL]
        recent = self._recent
        recent.append((T_now, self.detector.magnitude))
        if not contact:
            return None
        torque = finger_torque(
            obs.finger_angles,
            spec.stiffness,
            T_now,
            self._distal_shape_pose,
            spec.distal_mass,
            self.options.gravity,
        )
        if len(recent) == recent.maxlen and all(m >= self._steady_level for _, m in recent):
            torque = replace(
                torque,
                earlier=invert(T_now) @ recent[0][0],
                motion_tolerance=self._motion_tolerance,
            )
        return torque

    def metrics(self) -> dict[str, Any]:
        """Ground-truth metrics of the map now, with the sweeper's counts (never for the agent)."""
        placed = self.world.objects[0]
        out: dict[str, Any] = {}
        if placed.shape is not None:
            out.update(map_metrics(self.map, Solid(placed.shape, placed.pose, placed.name)))
        else:
            unknown = (
                "soundness_violations",
                "contact_error_max_mm",
                "contact_error_mean_mm",
                "coverage",
                "free_coverage",
            )
            out.update(dict.fromkeys(unknown))  # no ground-truth solid for a URDF
            out.update({"map_nodes": self.map.node_count(), "map_bytes": self.map.nbytes})
        out.update(self.sweeper.stats())
        out["rigid_collisions"] = self.world.rigid_collision_count
        # deepest the distal link sank into an object within its joint limits (ground
        # truth); past the sweeper's margin, its Empty voxels can be unsound
        out["finger_penetration_max_mm"] = 1000.0 * self.world.max_sensing_penetration
        return out

    def close(self) -> None:
        """Release the simulator."""
        self.world.close()

    def __enter__(self) -> EpisodeRuntime:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def run_episode(
    cfg: EpisodeConfig,
    progress: Callable[[float], None] | None = None,
    record: bool = False,
) -> EpisodeResult:
    """Run one closed-loop episode; ``progress`` gets the simulated time [s] now and then."""
    wall0 = time.perf_counter()
    strategy = make_strategy(cfg.strategy, **dict(cfg.strategy_options))
    with EpisodeRuntime(cfg) as rt:
        strategy.reset(rt.context, rt.first)
        command = None
        n_steps = round(cfg.budget / rt.options.time_step)
        rows: list[tuple[float, ...]] = []
        every = max(1, n_steps // 200)
        loop0 = time.perf_counter()
        for step in range(n_steps):
            tick = rt.tick(command)
            decision = strategy.next_command(tick, rt.sweeper)
            if decision is DONE:
                break
            command = decision
            if record:
                obs = tick.obs
                rows.append((obs.t, *obs.q_arm, *obs.finger_angles, float(tick.in_contact)))
            if progress is not None and step % every == 0:
                progress(rt.world.time)
        loop_wall = time.perf_counter() - loop0
        sim_time = rt.world.time
        placed = rt.world.objects[0]
        metrics = rt.metrics()
        vmap, sweeper, margin, tip_margin = rt.map, rt.sweeper, rt.margin, rt.tip_margin
        lo, hi = rt.target_lo, rt.target_hi
    planning = getattr(strategy, "planning_times", None)
    metrics.update(
        {
            "sim_time_s": sim_time,
            "wall_time_s": time.perf_counter() - wall0,
            "loop_wall_time_s": loop_wall,
            # simulated seconds per wall second of the closed loop (set-up and metrics excluded)
            "real_time_factor": sim_time / loop_wall if loop_wall > 0 else None,
            "planning_time_p50_s": float(np.median(planning)) if planning else None,
        }
    )
    trace = None
    if record and rows:
        a = np.asarray(rows)
        trace = {
            "t": a[:, 0],
            "q_arm": a[:, 1:8],
            "finger_angles": a[:, 8:10],
            "in_contact": a[:, 10],
        }
    return EpisodeResult(
        config=cfg,
        map=vmap,
        sweeper=sweeper,
        metrics=metrics,
        object_placement=dict(placed.placement),
        margin=margin,
        strategy=strategy.describe(),
        target=(lo.tolist(), hi.tolist()),
        trace=trace,
        tip_margin=tip_margin,
    )
