"""Shared helpers for explorer tests: shapes, seeded poses, exact non-penetration."""

from __future__ import annotations

import fcl
import numpy as np

from robots.poses import make_pose, random_rotation
from robots.shapes import Box, Capsule, Cylinder, Mesh, Shape, Sphere, l_block, u_channel

LINK_SHAPES: dict[str, Shape] = {
    "box": Box((0.02, 0.02, 0.06)),
    "thin_box": Box((0.013, 0.021, 0.047)),
    "capsule": Capsule(0.008, 0.04),
    "cylinder": Cylinder(0.01, 0.05),
    "sphere": Sphere(0.012),
    "mesh": l_block(0.03, 0.03, 0.012, 0.02),
}


def random_pose(rng: np.random.Generator, lo: float, hi: float) -> np.ndarray:
    return make_pose(random_rotation(rng), rng.uniform(lo, hi, 3))


def fcl_geometry(shape: Shape) -> fcl.CollisionGeometry:
    if isinstance(shape, Box):
        return fcl.Box(*shape.size)
    if isinstance(shape, Cylinder):
        return fcl.Cylinder(shape.radius, shape.height)
    if isinstance(shape, Capsule):
        return fcl.Capsule(shape.radius, shape.length)
    if isinstance(shape, Sphere):
        return fcl.Sphere(shape.radius)
    assert isinstance(shape, Mesh)
    m = fcl.BVHModel()
    m.beginModel(len(shape.vertices), len(shape.faces))
    m.addSubModel(np.asarray(shape.vertices), np.asarray(shape.faces))
    m.endModel()
    return m


def separation(a: Shape, Ta: np.ndarray, b: Shape, Tb: np.ndarray) -> float:
    """Distance between two solids (<= 0 when they touch or overlap).

    fcl treats meshes as surfaces, so a solid wholly inside a mesh solid would
    look separated: the centre of ``a`` is also checked against ``b``.
    """
    oa = fcl.CollisionObject(fcl_geometry(a), fcl.Transform(Ta[:3, :3], Ta[:3, 3]))
    ob = fcl.CollisionObject(fcl_geometry(b), fcl.Transform(Tb[:3, :3], Tb[:3, 3]))
    d = fcl.distance(oa, ob, fcl.DistanceRequest(), fcl.DistanceResult())
    centre_in_b = b.signed_distance((Ta[:3, 3] - Tb[:3, 3]) @ Tb[:3, :3])[0] < 0
    centre_b_in_a = a.signed_distance((Tb[:3, 3] - Ta[:3, 3]) @ Ta[:3, :3])[0] < 0
    if centre_in_b or centre_b_in_a:
        return -1.0
    return float(d)


OBJECTS: dict[str, Shape] = {
    "box": Box((0.06, 0.04, 0.05)),
    "cylinder": Cylinder(0.025, 0.06),
    "sphere": Sphere(0.03),
    "l_block": l_block(0.06, 0.06, 0.025, 0.05),
    "u_channel": u_channel(0.07, 0.05, 0.015, 0.05),
}


def arm_with_tip_at(kin, R: np.ndarray, tip, seed: np.ndarray) -> np.ndarray:
    """Arm angles [rad] that hold the straight finger with its tip face's centre at ``tip`` [m].

    ``R`` is the distal shape frame's orientation (its +z runs to the tip).
    """
    spec = kin.spec
    beyond = spec.tip_distance - float(spec.distal_pose[2, 3])
    r = kin.ik(spec.DISTAL, make_pose(R, np.asarray(tip, dtype=float) - R[:, 2] * beyond), seed)
    assert r.success
    return r.q


#: The box the sensing tests press on (its top at z = 0.08 m), and a target volume around it.
PRESS_BOX = {"kind": "box", "size": [0.06, 0.04, 0.08], "position": [0.5, 0.0]}
PRESS_TARGET = ((0.44, -0.05, 0.0), (0.56, 0.05, 0.11))


def press_onto(rt, R: np.ndarray, tip_xy, z_above: float, z_below: float, velocity: float,
               limit: float = 5.0):
    """Press the straight finger (orientation ``R``) down onto a surface until it is sensed.

    The finger first goes to its tip at ``(tip_xy, z_above)`` [m], clear of everything (no
    contact, no contact set yet), then presses towards ``z_below`` at ``velocity`` [rad/s].
    Returns the arm angles above, the time [s] the press began and the tick that sensed
    the contact; fails if none did within ``limit`` [s].
    """
    from robots.kinematics import READY_Q
    from sim.control import JointPath

    (x, y), kin = tip_xy, rt.kinematics
    q_above = arm_with_tip_at(kin, R, (x, y, z_above), np.array(READY_Q))
    tick = rt.tick(JointPath(np.array([q_above]), max_velocity=0.5))
    while not tick.path_done:
        tick = rt.tick()
    assert not tick.in_contact and not rt.sweeper.sets, "touched before the press"
    q_below = arm_with_tip_at(kin, R, (x, y, z_below), q_above)
    tick = rt.tick(JointPath(np.array([q_below]), max_velocity=velocity))
    t0 = tick.obs.t
    while not tick.in_contact:
        tick = rt.tick()
        assert tick.obs.t - t0 < limit, "the press was never sensed"
    return q_above, t0, tick
