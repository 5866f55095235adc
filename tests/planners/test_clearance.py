"""The arm's clearance from a box and from any obstacle: one arm model, always conservative."""

import numpy as np
import pytest

from planners.clearance import (
    BoxClearance,
    obb_overlaps_aabb,
    obb_overlaps_aabb_reference,
    rigid_gap,
)
from planners.geometry import volume_samples
from robots.poses import random_rotation

LO, HI = np.array([0.45, -0.05, 0.0]), np.array([0.55, 0.05, 0.1])


def _box_distance(p: np.ndarray) -> np.ndarray:
    return np.linalg.norm(np.maximum(np.maximum(LO - p, p - HI), 0.0), axis=1)


@pytest.fixture(scope="module")
def body_samples(planner):
    """Points (in each body's frame) filling every rigid body, 5 mm apart."""
    bodies = planner.geometry.bodies
    return bodies, [volume_samples(b.shape, 0.005) for b in bodies]


def _world_points(planner, bodies, samples, q):
    poses = planner.kinematics.rigid_body_poses(q, bodies)
    return [s @ T[:3, :3].T + T[:3, 3] for s, T in zip(samples, poses, strict=True)]


def test_compiled_box_clearance_agrees_with_its_numpy_twin(planner):
    clear = BoxClearance(planner.geometry, LO, HI, 0.01)
    rng = np.random.default_rng(6)
    lo, hi = planner.geometry.lower, planner.geometry.upper
    outcomes = set()
    for _ in range(300):
        q = rng.uniform(lo, hi)
        fast = clear.rigid_ok(q)
        assert fast == clear.rigid_ok_reference(q)
        outcomes.add(fast)
    assert outcomes == {True, False}


def test_a_clear_configuration_keeps_every_point_of_every_body_off_the_box(planner,
                                                                            body_samples):
    """What the covers call clear is clear for the exact bodies (spheres, cylinders, box)."""
    bodies, samples = body_samples
    clearance = 0.01
    clear = BoxClearance(planner.geometry, LO, HI, clearance, table_z=0.0)
    rng = np.random.default_rng(7)
    lo, hi = planner.geometry.lower, planner.geometry.upper
    checked = 0
    for _ in range(400):
        q = rng.uniform(lo, hi)
        if not clear.rigid_ok(q):
            continue
        checked += 1
        for b, pts in zip(bodies, _world_points(planner, bodies, samples, q), strict=True):
            assert _box_distance(pts).min() > clearance, b.link
            if b.link not in ("panda_link0", "panda_link1"):  # they stand on the table
                assert pts[:, 2].min() > clearance, b.link
    assert checked > 50


def test_a_box_at_a_body_is_not_clear_and_a_far_one_is(planner):
    q = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])
    for T in planner.kinematics.rigid_body_poses(q)[3:]:  # bodies off the base
        c = T[:3, 3]
        assert not BoxClearance(planner.geometry, c - 0.001, c + 0.001, 0.0).rigid_ok(q)
    far = np.array([5.0, 5.0, 5.0])
    assert BoxClearance(planner.geometry, far, far + 0.1, 0.01).rigid_ok(q)
    assert not BoxClearance(planner.geometry, far, far + 0.1, 0.01, table_z=2.0).rigid_ok(q)


def test_rigid_gap_is_a_lower_bound_on_the_exact_gap(planner, body_samples):
    bodies, samples = body_samples
    rng = np.random.default_rng(8)
    lo, hi = planner.geometry.lower, planner.geometry.upper
    for _ in range(60):
        q = rng.uniform(lo, hi)
        gap = rigid_gap(planner.geometry, q, _box_distance, table_z=-1.0)
        exact = min(_box_distance(p).min() for p in _world_points(planner, bodies, samples, q))
        assert gap <= exact + 1e-12


def test_the_oriented_box_test_never_misses_an_overlap():
    rng = np.random.default_rng(3)
    for _ in range(300):
        R = random_rotation(rng)
        c, h = rng.uniform(-0.2, 0.2, 3), rng.uniform(0.01, 0.08, 3)
        hb = rng.uniform(0.01, 0.08, 3)
        pts = rng.uniform(-1.0, 1.0, (2000, 3)) * h @ R.T + c
        if np.any(np.all(np.abs(pts) <= hb, axis=1)):
            assert obb_overlaps_aabb(c, R, h, np.zeros(3), hb)


def test_the_compiled_oriented_box_test_agrees_with_its_numpy_twin():
    rng = np.random.default_rng(4)
    hits = 0
    for _ in range(3000):
        R = random_rotation(rng) if rng.uniform() < 0.8 else np.eye(3)
        c, h = rng.uniform(-0.15, 0.15, 3), rng.uniform(0.005, 0.08, 3)
        cb, hb = rng.uniform(-0.05, 0.05, 3), rng.uniform(0.01, 0.08, 3)
        fast = obb_overlaps_aabb(c, R, h, cb, hb)
        assert fast == obb_overlaps_aabb_reference(c, R, h, cb, hb)
        hits += fast
    assert 300 < hits < 2700  # both outcomes are exercised
