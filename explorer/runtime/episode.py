"""The closed loop of an episode (DESIGN.md, "One control tick").

Each tick: simulator observation -> Pinocchio link poses -> contact detector ->
sweeper -> strategy -> arm command. :class:`EpisodeRuntime` holds the world, the
kinematics, the map, the sweeper and the detector and runs one tick;
:func:`drive` runs a :class:`~explorer.runtime.strategy.Strategy` in it. Nothing
here computes a metric: ground truth is :mod:`explorer.evaluation`'s.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from explorer.map.voxel_map import VoxelMap
from explorer.runtime.config import EpisodeConfig
from explorer.runtime.prior import TargetPrior, camera_prior, explicit_prior
from explorer.runtime.strategy import DONE, Strategy, StrategyContext, Tick
from explorer.sweeping.contact_model import FrictionCone, TorqueReading, finger_torque
from explorer.sweeping.detector import ContactDetector, DetectorOptions, StallDetector
from explorer.sweeping.sweeper import Sweeper, SweeperOptions
from robots.kinematics import FingerArmKinematics
from robots.poses import invert
from robots.shapes import Box, Cylinder, Sphere
from sim.noise import NoiseModel, worst_case_link_error
from sim.observation import Observation
from sim.world import World, WorldOptions

#: How far [m] pybullet lets a finger link sink into an object it presses on so that
#: the compliant joint bends (measured: 0.06 mm; see sim's tests). A contact force
#: whose line passes near the joint bends it too little to be sensed, and the link
#: then sinks deeper (measured with the shipped strategies: 0.66 mm on the L-block,
#: 1.8 mm on the U-channel's rim, 1.1 mm on a 25 mm sphere, where it left 4 unsound
#: voxels); ``finger_penetration_max_mm`` in the metrics reports it. It was 0.2 mm until
#: ``planned`` stroked: a finger sliding pressed on a superquadric's hull went 0.243 mm
#: into its true solid (``gen:superquadric:101``, seed 0, 120 s; pokes had reached
#: 0.151 mm over issue 14's 600 episodes), so the margin that must cover it is 0.3 mm.
PENETRATION_BOUND = 0.0003
#: How far [m] the distal link's tip may sink unsensed into an object. It was 1.9 mm with
#: pybullet's default solver (1.84 mm measured on the U-channel's rim). With the stiff
#: solver, 4 sub-steps and the stall guard the finger still went 0.22 mm into
#: superquadrics and 0.28 mm into a box's corner (an earlier figure, 0.069 mm, read convex
#: meshes' depths 1 mm too shallow); the objects' skin (:data:`sim.world_options.OBJECT_SKIN`)
#: takes 0.1 mm of that. Kept at twice :data:`PENETRATION_BOUND`, which the slow
#: soundness test asserts, for objects nobody measured.
BLIND_SINKING_BOUND = 0.0006
#: Stretch [s] over which a held contact's motion is checked (the motion test of
#: :mod:`explorer.sweeping.contact_model`): short enough that a sliding contact's point of
#: the finger moves little along the surface's curve, long enough to see motion.
STEADY_WINDOW = 0.05
#: Numerical slack [m] of the motion test.
MOTION_SLACK = 0.0001


def sweeper_margin(noise: NoiseModel, kin: FingerArmKinematics, links: list[str],
                   penetration: float = PENETRATION_BOUND) -> float:
    """Margin [m] that covers the worst-case link error of ``noise`` plus ``penetration`` [m]."""
    bounds = worst_case_link_error(noise, kin)
    return float(max(bounds.get(n, 0.0) for n in links) + penetration)


def object_bounds(world: World) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The true axis-aligned box [m] of the world's object (ground truth: the camera's).

    Exact for the primitives, the vertices' box for a mesh; for a URDF, pybullet's
    (slightly loose) box of its links.
    """
    placed = world.objects[0]
    shape, T = placed.shape, placed.pose
    R, t = T[:3, :3], T[:3, 3]
    if isinstance(shape, Box):
        h = np.abs(R) @ shape.half_extents
        return t - h, t + h
    if isinstance(shape, Sphere):
        return t - shape.radius, t + shape.radius
    if isinstance(shape, Cylinder) and abs(R[2, 2]) > 1.0 - 1e-12:
        h = np.array([shape.radius, shape.radius, 0.5 * shape.height])
        return t - h, t + h
    if shape is not None:
        v = np.asarray(shape.to_trimesh().vertices) @ R.T + t
        return v.min(axis=0), v.max(axis=0)
    import pybullet as pb

    cid = world.client
    boxes = [pb.getAABB(placed.body, -1, physicsClientId=cid)]
    boxes += [pb.getAABB(placed.body, i, physicsClientId=cid)
              for i in range(pb.getNumJoints(placed.body, physicsClientId=cid))]
    lo = np.min([b[0] for b in boxes], axis=0)
    hi = np.max([b[1] for b in boxes], axis=0)
    return np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)


def target_prior(world: World, cfg: EpisodeConfig) -> TargetPrior:
    """The episode's target volume: ``cfg.target`` if given, else the camera's draw."""
    lo, hi = object_bounds(world)
    if cfg.target is not None:
        if cfg.target_slice:
            return explicit_prior(cfg.target[0], cfg.target[1])
        return explicit_prior(cfg.target[0], cfg.target[1], lo, hi)
    return camera_prior(lo, hi, cfg.seed, cfg.target_prior)


class EpisodeRuntime:
    """The world, kinematics, map, sweeper and detector of one episode, and its tick.

    :func:`run_episode` drives it with a strategy; the Gymnasium environment
    (:mod:`explorer.runtime.gym_env`) drives it with actions. Close it (or use it as a
    context manager) to release the simulator.
    """

    def __init__(self, cfg: EpisodeConfig) -> None:
        self.config = cfg
        self.noise = NoiseModel.from_name(cfg.noise)
        self.options = WorldOptions(noise=self.noise, object_skin=cfg.object_skin)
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
                else max(0.0, BLIND_SINKING_BOUND - self.margin)
            )
            self.prior = target_prior(world, cfg)
            self.target_lo, self.target_hi = self.prior.lo, self.prior.hi
            threshold = float(np.deg2rad(cfg.contact_threshold_deg))
            self.map = VoxelMap.from_bounds(self.target_lo, self.target_hi, cfg.resolution)
            self.sweeper = Sweeper(
                self.map,
                links,
                sensing,
                SweeperOptions(
                    margin=self.margin,
                    span_threshold=cfg.span_threshold,
                    thickness_threshold=(None if cfg.contact_thickness is None
                                         else cfg.contact_thickness * cfg.resolution),
                    contact_radius=(None if cfg.contact_radius is None
                                    else cfg.contact_radius * cfg.resolution),
                    tip_margin=self.tip_margin,
                    edge_radius=world.spec.edge_radius,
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
            # the arm's tracking error, the second contact channel: the fingertip
            # (finger straight) is a fixed point of the proximal link's frame
            self.stall = None if cfg.stall_lag is None else StallDetector(cfg.stall_lag)
            straight = self.kinematics.link_poses(np.zeros(len(world.arm_lower)))
            tip = np.array([0.0, 0.0, spec.tip_distance - float(spec.distal_pose[2, 3]), 1.0])
            self._tip_in_proximal = invert(straight[spec.PROXIMAL]) @ straight[spec.DISTAL] @ tip
            self._cmd_tip: tuple[tuple[float, ...], NDArray[np.float64]] | None = None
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
        bent = self.detector.update(obs.finger_angles, obs.t)
        stalled = False
        if self.stall is not None:
            stalled = self.stall.update(self._tip_lag(poses))
        contact = bent or stalled
        torque = None
        if self.config.friction_cone is not None:
            # the single-contact tests read the joint's torque: only a bent joint has one
            torque = self._torque_reading(obs, poses, bent)
        update = self.sweeper.update(poses, contact, obs.t, torque)
        return Tick(obs, contact, update, self.world.path_done, stalled)

    def _tip_lag(self, poses: Mapping[str, NDArray[np.float64]]) -> float:
        """How far [m] the fingertip (finger straight) is from where the arm was commanded."""
        q_cmd = self.world.commanded()
        key = tuple(q_cmd.tolist())
        if self._cmd_tip is None or self._cmd_tip[0] != key:  # the arm at rest: no new FK
            T = self.kinematics.link_poses(q_cmd)[self.world.spec.PROXIMAL]
            self._cmd_tip = (key, T @ self._tip_in_proximal)
        here = poses[self.world.spec.PROXIMAL] @ self._tip_in_proximal
        return float(np.linalg.norm((self._cmd_tip[1] - here)[:3]))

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

    def close(self) -> None:
        """Release the simulator."""
        self.world.close()

    def __enter__(self) -> EpisodeRuntime:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


@dataclass(frozen=True)
class LoopResult:
    """What driving a strategy through an episode's loop produced.

    Attributes:
        sim_time: simulated time [s] at the end.
        loop_wall: wall time [s] of the loop (set-up excluded).
        physics_wall: of that, the time [s] inside pybullet's ``stepSimulation``.
        trace: with ``record``, per tick: ``t`` [s], ``q_arm`` (n, 7) [rad],
            ``finger_angles`` (n, 2) [rad] and ``in_contact`` (n,); else None.
    """

    sim_time: float
    loop_wall: float
    physics_wall: float
    trace: dict[str, NDArray[np.float64]] | None


def drive(
    rt: EpisodeRuntime,
    strategy: Strategy,
    budget: float,
    progress: Callable[[float], None] | None = None,
    record: bool = False,
    observer: Callable[[Tick, EpisodeRuntime], None] | None = None,
) -> LoopResult:
    """Run ``strategy`` in ``rt``'s closed loop for ``budget`` [s] or until it is done.

    ``progress`` gets the simulated time [s] now and then; ``observer`` (a recorder,
    say: :class:`explorer.io.recording.EpisodeRecorder`) gets every tick after the
    sweeper's update, with the runtime, and must not change either.
    """
    strategy.reset(rt.context, rt.first)
    command = None
    n_steps = round(budget / rt.options.time_step)
    rows: list[tuple[float, ...]] = []
    every = max(1, n_steps // 200)
    loop0, physics0 = time.perf_counter(), rt.world.physics_wall_time
    for step in range(n_steps):
        tick = rt.tick(command)
        if observer is not None:
            observer(tick, rt)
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
    physics_wall = rt.world.physics_wall_time - physics0
    trace = None
    if record and rows:
        a = np.asarray(rows)
        trace = {
            "t": a[:, 0],
            "q_arm": a[:, 1:8],
            "finger_angles": a[:, 8:10],
            "in_contact": a[:, 10],
        }
    return LoopResult(rt.world.time, loop_wall, physics_wall, trace)
