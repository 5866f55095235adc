"""Grasp trials in simulation: the Panda hand executes candidates on a dynamic copy of the object.

Each trial is a fresh pybullet client (DIRECT): the table (top at z = 0), the
object as a dynamic body placed from its spec (ground truth: the ``object``
entry of ``episode.json``), and a free-floating Panda hand
(:class:`sim.hand.PandaHand`). The hand starts ``pre_grasp`` back along the
approach with the jaws at the candidate's width, moves straight to the grasp,
closes with ``grip_force``, lifts ``lift`` along world z and holds ``hold``.
Success: the object rose at least ``success_lift`` and both fingers still touch
it. Ground truth is used only to place the object and to judge success. A
trial is deterministic; ``seed`` only drives the optional placement jitter.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pybullet as pb

from explorer.exceptions import InvalidInputError
from explorer.grasping.candidates import GraspCandidate
from robots.hand import panda_hand_geometry
from robots.shapes import Box, Cylinder, Shape, Sphere
from sim.exceptions import ObjectSpecError
from sim.hand import PandaHand
from sim.objects import build_shape
from sim.world import TABLE_HALF_EXTENTS


@dataclass(frozen=True)
class TrialOptions:
    """Options of a grasp trial.

    Attributes:
        mass: object mass [kg].
        friction: lateral friction of object and finger pads.
        grip_force: force [N] per finger when closing.
        pre_grasp: start of the approach [m] back from the grasp along hand z.
        approach_time: duration [s] of the approach.
        close_time: duration [s] of closing.
        lift: lift height [m].
        lift_time: duration [s] of the lift.
        hold: time [s] held after the lift.
        success_lift: least rise [m] of the object for success.
        time_step: physics step [s].
        jitter: standard deviation [m] of a horizontal placement error (0: exact).
    """

    mass: float = 0.2
    friction: float = 1.0
    grip_force: float = 40.0
    pre_grasp: float = 0.05
    approach_time: float = 1.0
    close_time: float = 0.8
    lift: float = 0.05
    lift_time: float = 1.0
    hold: float = 2.0
    success_lift: float = 0.045
    time_step: float = 1.0 / 240.0
    jitter: float = 0.0

    def __post_init__(self) -> None:
        for name, v in asdict(self).items():
            if not np.isfinite(v) or v < 0 or (v == 0 and name not in ("jitter", "pre_grasp")):
                raise InvalidInputError(f"TrialOptions.{name} must be positive, got {v!r}")


@dataclass(frozen=True)
class TrialResult:
    """Outcome of one trial.

    Attributes:
        success: lifted at least ``success_lift`` and still held by both fingers.
        rise: how far [m] the object rose.
        held: both fingers touch the object at the end.
        touched_early: the hand touched the object before closing (a collision).
        final_opening: jaw opening [m] at the end.
    """

    success: bool
    rise: float
    held: bool
    touched_early: bool
    final_opening: float


def _dynamic_object(shape: Shape, spec: Mapping[str, Any], opt: TrialOptions, client: int,
                    offset: np.ndarray) -> tuple[int, float]:
    pos = [float(v) for v in spec["position"]]
    if len(pos) != 3:
        raise InvalidInputError(f"the object spec needs its full position [x, y, z], got {pos}")
    yaw = float(spec.get("yaw", 0.0))
    quat = [0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)]
    if isinstance(shape, Box):
        col = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=list(shape.half_extents),
                                      physicsClientId=client)
    elif isinstance(shape, Cylinder):
        col = pb.createCollisionShape(pb.GEOM_CYLINDER, radius=shape.radius, height=shape.height,
                                      physicsClientId=client)
    elif isinstance(shape, Sphere):
        col = pb.createCollisionShape(pb.GEOM_SPHERE, radius=shape.radius, physicsClientId=client)
    else:  # a dynamic mesh collides as its convex hull in bullet
        tm = shape.to_trimesh()
        col = pb.createCollisionShape(pb.GEOM_MESH, vertices=np.asarray(tm.vertices).tolist(),
                                      physicsClientId=client)
    body = pb.createMultiBody(opt.mass, col, -1, [pos[0] + offset[0], pos[1] + offset[1], pos[2]],
                              quat, physicsClientId=client)
    pb.changeDynamics(body, -1, lateralFriction=opt.friction, spinningFriction=0.002,
                      rollingFriction=0.0005, physicsClientId=client)
    return body, pos[2]


def run_trial(cand: GraspCandidate, object_spec: Mapping[str, Any],
              options: TrialOptions | None = None, seed: int = 0) -> TrialResult:
    """Execute one candidate on a dynamic copy of the object (see the module docstring)."""
    opt = options or TrialOptions()
    shape = build_shape(object_spec)
    if shape is None:
        raise ObjectSpecError("a URDF object cannot be made dynamic for a grasp trial")
    rng = np.random.default_rng(seed)
    offset = rng.normal(0.0, opt.jitter, 2) if opt.jitter > 0 else np.zeros(2)
    cid = pb.connect(pb.DIRECT)
    try:
        pb.setGravity(0, 0, -9.81, physicsClientId=cid)
        pb.setTimeStep(opt.time_step, physicsClientId=cid)
        pb.setPhysicsEngineParameter(numSolverIterations=100, physicsClientId=cid)
        table_col = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=list(TABLE_HALF_EXTENTS),
                                            physicsClientId=cid)
        table = pb.createMultiBody(0, table_col, -1, [0, 0, -TABLE_HALF_EXTENTS[2]],
                                   physicsClientId=cid)
        pb.changeDynamics(table, -1, lateralFriction=0.5, physicsClientId=cid)
        obj, _ = _dynamic_object(shape, object_spec, opt, cid, offset)
        steps = lambda t: max(1, round(t / opt.time_step))  # noqa: E731
        for _ in range(steps(0.2)):  # let it settle on the table
            pb.stepSimulation(physicsClientId=cid)
        z0 = pb.getBasePositionAndOrientation(obj, physicsClientId=cid)[0][2]
        R = cand.rotation
        quat = cand.quaternion_xyzw
        origin = cand.hand_origin(panda_hand_geometry().tcp)
        z = R[:, 2]
        start = origin - opt.pre_grasp * z
        hand = PandaHand(cid, start, quat, cand.width, friction=opt.friction)
        touched = False
        n = steps(opt.approach_time)
        for k in range(1, n + 1):
            hand.move_to(start + (origin - start) * k / n, quat)
            pb.stepSimulation(physicsClientId=cid)
            if pb.getContactPoints(hand.body, obj, linkIndexA=-1, physicsClientId=cid):
                touched = True
        hand.command_opening(0.0, opt.grip_force, speed=0.05)
        for _ in range(steps(opt.close_time)):
            pb.stepSimulation(physicsClientId=cid)
        n = steps(opt.lift_time)
        for k in range(1, n + 1):
            hand.move_to(origin + np.array([0.0, 0.0, opt.lift * k / n]), quat)
            pb.stepSimulation(physicsClientId=cid)
        for _ in range(steps(opt.hold)):
            pb.stepSimulation(physicsClientId=cid)
        rise = pb.getBasePositionAndOrientation(obj, physicsClientId=cid)[0][2] - z0
        held = all(hand.touching(obj))
        return TrialResult(bool(rise >= opt.success_lift and held), float(rise), held, touched,
                           hand.opening())
    finally:
        pb.disconnect(physicsClientId=cid)


def try_grasps(cands: Sequence[GraspCandidate], object_spec: Mapping[str, Any], top: int = 5,
               seed: int = 0, options: TrialOptions | None = None) -> dict[str, Any]:
    """Run trials of the ``top`` best candidates; returns ``success_rate``, ``tried`` and details.

    ``success_rate`` is None when there is nothing to try.
    """
    if top < 1:
        raise InvalidInputError(f"top must be >= 1, got {top}")
    results = [run_trial(c, object_spec, options, seed + i) for i, c in enumerate(cands[:top])]
    ok = sum(r.success for r in results)
    return {
        "success_rate": ok / len(results) if results else None,
        "tried": len(results),
        "succeeded": ok,
        "trials": [{"rank": i + 1, **asdict(r)} for i, r in enumerate(results)],
    }


def episode_object(map_path: str | Path) -> dict[str, Any]:
    """The ``object`` entry of the ``episode.json`` beside a ``map.npz`` (the placement used).

    Raises:
        InvalidInputError: no readable ``episode.json`` with an ``object`` entry there.
    """
    path = Path(map_path).with_name("episode.json")
    try:
        data = json.loads(path.read_text())
        obj = data["object"]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise InvalidInputError(
            f"a grasp trial needs the object's placement: no readable {path} with an "
            f"'object' entry ({exc})"
        ) from exc
    if not isinstance(obj, dict):
        raise InvalidInputError(f"{path}: 'object' must be a mapping, got {obj!r}")
    return obj
