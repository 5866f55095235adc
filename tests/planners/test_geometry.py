import numpy as np
import pytest

from planners.geometry import LINK_ORDER, READY_Q, sphere_cover
from robots.shapes import Box, Capsule, Cylinder, Sphere


@pytest.fixture(scope="module")
def qs(planner):
    g = planner.geometry
    return np.random.default_rng(0).uniform(g.lower, g.upper, (50, 7))


def test_batched_fk_matches_pinocchio(planner, qs):
    g, k = planner.geometry, planner.kinematics
    np.testing.assert_allclose(g.joint_frames(qs), g.joint_frames_reference(qs), atol=1e-12)
    for q in qs[:10]:
        for a, b in zip(k.rigid_body_poses(q, g.bodies), g.body_poses(q), strict=True):
            np.testing.assert_allclose(a, b, atol=1e-12)
        np.testing.assert_allclose(k.link_poses(q)[k.spec.DISTAL], g.distal_pose(q)[0],
                                   atol=1e-12)


@pytest.mark.parametrize("shape", [Box((0.02, 0.02, 0.06)), Cylinder(0.09, 0.283),
                                   Capsule(0.03, 0.1), Sphere(0.05), Box((0.1, 0.01, 0.03))])
def test_sphere_cover_contains_the_shape(shape):
    centers, radii = sphere_cover(shape, 0.01)
    lo, hi = shape.local_bounds()
    p = np.random.default_rng(1).uniform(lo, hi, (20000, 3))
    p = p[shape.contains(p)]
    d = np.linalg.norm(p[:, None] - centers[None], axis=2) - radii
    assert np.all(d.min(axis=1) <= 1e-12)


def test_motion_bound_bounds_every_point(planner):
    g = planner.geometry
    rng = np.random.default_rng(2)
    for _ in range(20):
        q0 = rng.uniform(g.lower, g.upper)
        q1 = q0 + rng.normal(0, 0.3, 7)
        t = np.linspace(0, 1, 200)[:, None]
        F = g.joint_frames(q0 + (q1 - q0) * t)
        pts = np.concatenate([g.rigid.world(F), g.distal.world(F)], axis=1)
        travelled = np.linalg.norm(np.diff(pts, axis=0), axis=2).sum(axis=0)
        assert travelled.max() <= g.motion_bound(q1 - q0)[0] + 1e-9


def test_compiled_self_collision_matches_numpy(planner, qs):
    g = planner.geometry
    F = g.joint_frames(qs)
    np.testing.assert_allclose(g.self_collision_gap(F),
                               g.capsule_gaps(F, *g.self_pairs).min(axis=1), atol=1e-6)


def test_self_collision_is_conservative_against_fcl(planner):
    fcl = pytest.importorskip("fcl")
    g, k = planner.geometry, planner.kinematics
    ignored = set(g.ignored_link_pairs)

    def geom(shape):
        if isinstance(shape, Sphere):
            return fcl.Sphere(shape.radius)
        if isinstance(shape, Cylinder):
            return fcl.Cylinder(shape.radius, shape.height)
        return fcl.Box(*shape.size)

    bodies = g.bodies
    rng = np.random.default_rng(3)
    checked = 0
    for q in rng.uniform(g.lower, g.upper, (300, 7)):
        if g.self_collision_gap(g.joint_frames(q))[0] <= 0.0:
            continue
        checked += 1
        objs = [fcl.CollisionObject(geom(b.shape), fcl.Transform(T[:3, :3], T[:3, 3]))
                for b, T in zip(bodies, k.rigid_body_poses(q, bodies), strict=True)]
        order = [b.link for b in bodies]
        for i in range(len(bodies)):
            for j in range(i + 1, len(bodies)):
                a, b = order[i], order[j]
                pair = tuple(sorted((a, b), key=LINK_ORDER.index))
                if a == b or pair in ignored:
                    continue
                res = fcl.CollisionResult()
                fcl.collide(objs[i], objs[j], fcl.CollisionRequest(), res)
                assert not res.is_collision, (q, a, b)
    assert checked > 50


def test_ready_pose_is_self_collision_free(planner):
    g = planner.geometry
    assert g.self_collision_gap(g.joint_frames(READY_Q))[0] > 0.0


def test_segment_distance_with_a_point_is_the_distance_to_the_segment():
    """A ball (a capsule of zero length) against a capsule, either way round.

    The numpy twin once measured from the segment's first end: not conservative.
    """
    from planners.geometry import _segment_distance

    a, b = np.array([0.0, 0.0, 0.0]), np.array([1.0, 0.0, 0.0])
    rng = np.random.default_rng(3)
    for p in rng.uniform(-1.0, 2.0, (50, 3)):
        along = np.clip(p[0], 0.0, 1.0)
        want = np.linalg.norm(p - np.array([along, 0.0, 0.0]))
        assert _segment_distance(a, b, p, p) == pytest.approx(want, abs=1e-12)
        assert _segment_distance(p, p, a, b) == pytest.approx(want, abs=1e-12)
    assert _segment_distance(a, a, b, b) == pytest.approx(1.0)
