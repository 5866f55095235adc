"""The single-contact friction-cone test that narrows new contact sets."""

from __future__ import annotations

import math

import numpy as np
import pytest

from explorer.exceptions import InvalidInputError
from explorer.runtime.config import EpisodeConfig
from explorer.runtime.episode import EpisodeRuntime
from explorer.strategies import DONE, make_strategy
from explorer.sweeping.contact_model import FrictionCone, TorqueReading, finger_torque
from robots.finger import FingerSpec
from robots.poses import make_pose
from robots.shapes import Box

#: The default distal link: 20 x 20 x 60 mm, joint 36 mm below its centre.
LINK = Box((0.02, 0.02, 0.06))
PIVOT = np.array([0.0, 0.0, -0.036])
AXES = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])


def reading(direction: tuple[float, float]) -> TorqueReading:
    return TorqueReading(PIVOT, AXES, 0.03 * np.asarray(direction, dtype=float))


def face_points(normal: tuple[float, float, float], n: int = 50) -> np.ndarray:
    rng = np.random.default_rng(0)
    half = np.array([0.01, 0.01, 0.03])
    p = rng.uniform(-1, 1, (n, 3)) * half
    p[:, 2] = np.abs(p[:, 2])  # the far half: near the joint, friction turns either way
    k = int(np.argmax(np.abs(normal)))
    p[:, k] = np.sign(normal[k]) * half[k]
    return p


def test_a_push_on_one_face_excludes_the_opposite_and_the_side_faces() -> None:
    # a push on the -y face towards +y turns the link about -x
    cone = FrictionCone(friction=1.0, tolerance_deg=15.0)
    r = reading((-1.0, 0.0))
    for normal, expected in [((0, -1, 0), True), ((0, 1, 0), False),
                             ((1, 0, 0), False), ((-1, 0, 0), False)]:  # fmt: skip
        n = np.tile(np.asarray(normal, float), (50, 1))
        ok = cone.admits(face_points(normal), n, r)
        assert ok.all() == expected and ok.any() == expected, normal


def test_the_tip_face_stays_a_candidate_with_friction() -> None:
    # friction on the tip can turn the link either way: it cannot be excluded
    n = np.tile([0.0, 0.0, 1.0], (50, 1))
    for d in [(-1.0, 0.0), (1.0, 0.0), (0.0, 1.0), (0.6, -0.8)]:
        assert FrictionCone(friction=0.5).admits(face_points((0, 0, 1)), n, reading(d)).all()


def test_frictionless_tip_only_where_the_normal_force_turns_the_right_way() -> None:
    x = np.array([[0.0, 0.008, 0.03], [0.0, -0.008, 0.03]])
    n = np.tile([0.0, 0.0, 1.0], (2, 1))
    # F = -z at +y gives torque about -x, at -y about +x
    ok = FrictionCone(friction=0.0, tolerance_deg=5.0).admits(x, n, reading((-1.0, 0.0)))
    assert ok.tolist() == [True, False]


def _brute_min_angle(x, n, u, mu, pivot=PIVOT, axes=AXES, samples=4000, seed=0):
    """Smallest angle between u and the torque of any force in the (filled) cone."""
    rng = np.random.default_rng(seed)
    helper = np.array([1.0, 0, 0]) if abs(n[0]) < 0.9 else np.array([0, 1.0, 0])
    t1 = np.cross(n, helper)
    t1 /= np.linalg.norm(t1)
    t2 = np.cross(n, t1)
    ang = rng.uniform(0, 2 * np.pi, samples)
    rad = mu * np.sqrt(rng.uniform(0, 1, samples))
    rad[: samples // 4] = mu  # the boundary, where the extremes are
    F = -n + rad[:, None] * (np.cos(ang)[:, None] * t1 + np.sin(ang)[:, None] * t2)
    T = np.cross(x - pivot, F) @ axes.T
    L = np.linalg.norm(T, axis=1)
    ok = L > 1e-12
    c = (T[ok] @ u) / L[ok]
    return math.degrees(math.acos(np.clip(c.max(), -1, 1))) if ok.any() else 0.0


def test_agrees_with_a_brute_force_search_of_the_cone() -> None:
    rng = np.random.default_rng(7)
    cone = FrictionCone(friction=0.6, tolerance_deg=10.0, rays=16)
    mu_out = cone.friction / math.cos(math.pi / cone.rays)
    for _ in range(300):
        x = rng.uniform(-0.03, 0.03, 3)
        n = rng.normal(size=3)
        n /= np.linalg.norm(n)
        u = rng.normal(size=2)
        u /= np.linalg.norm(u)
        got = bool(cone.admits(x[None], n[None], TorqueReading(PIVOT, AXES, u))[0])
        inner = _brute_min_angle(x, n, u, cone.friction)
        outer = _brute_min_angle(x, n, u, mu_out * 1.01)
        if inner <= cone.tolerance_deg - 0.5:
            assert got, (x, n, u, inner)  # never drops a point the cone admits
        if outer > cone.tolerance_deg + 0.5:
            assert not got, (x, n, u, outer)  # and admits no more than its polygon


def test_the_compiled_test_agrees_with_its_numpy_twin() -> None:
    rng = np.random.default_rng(11)
    for mu, tol in [(0.0, 5.0), (0.4, 10.0), (1.0, 15.0), (2.0, 30.0)]:
        cone = FrictionCone(friction=mu, tolerance_deg=tol)
        x = rng.uniform(-0.04, 0.04, (3000, 3))
        n = rng.normal(size=(3000, 3))
        n /= np.linalg.norm(n, axis=1, keepdims=True)
        n[:500] = np.eye(3)[rng.integers(0, 3, 500)] * rng.choice([-1, 1], (500, 1))
        r = reading(tuple(rng.normal(size=2)))
        fast, ref = cone.admits(x, n, r), cone.admits_reference(x, n, r)
        assert np.array_equal(fast, ref)
        assert 0 < fast.sum() < len(fast)


def test_voxels_near_an_edge_try_both_faces() -> None:
    cone = FrictionCone(friction=0.3, tolerance_deg=10.0)
    # voxel centred just outside the -y/+x edge, mid-length: the -y face explains
    # a push towards +y (torque about -x); the +x face alone would not
    c = np.array([[0.0105, -0.0105, 0.0]])
    assert cone.admits_voxels(LINK, c, 0.001, 0.0005, reading((-1.0, 0.0)))[0]
    # the same voxel cannot explain a push from the opposite side (torque about +x)
    assert not cone.admits_voxels(LINK, c, 0.001, 0.0005, reading((1.0, 0.0)))[0]


def _shell_voxels(res: float = 0.001) -> np.ndarray:
    """Centres (link frame) of the voxels on the default link's surface shell."""
    g = np.arange(-0.0125, 0.0126, res)
    z = np.arange(-0.0325, 0.0326, res)
    c = np.stack(np.meshgrid(g, g, z, indexing="ij"), axis=-1).reshape(-1, 3)
    d = LINK.signed_distance(c)
    return c[(d > -0.0005) & (d <= 0.0014)]


def test_motion_along_the_axis_rules_out_the_tip_face_but_not_the_pushed_side() -> None:
    cone = FrictionCone(friction=1.0, tolerance_deg=15.0)
    c = _shell_voxels()
    still = reading((-1.0, 0.0))
    moved = TorqueReading(PIVOT, AXES, still.torque,
                          earlier=make_pose(translation=(0.0, 0.0, -0.001)),  # came 1 mm along +z
                          motion_tolerance=0.0003)  # fmt: skip
    a = cone.admits_voxels(LINK, c, 0.001, 0.0005, still)
    b = cone.admits_voxels(LINK, c, 0.001, 0.0005, moved)
    tip = (c[:, 2] > 0.0295) & (np.abs(c[:, 0]) < 0.008) & (np.abs(c[:, 1]) < 0.008)
    front = (c[:, 1] < -0.0095) & (np.abs(c[:, 0]) < 0.008) & (c[:, 2] > 0.0) & (c[:, 2] < 0.028)
    assert a[tip].all() and not b[tip].any()  # friction alone keeps the tip face; motion not
    assert a[front].all() and b[front].all()  # the pushed face moved along itself: kept
    edge = (c[:, 1] < -0.0095) & (c[:, 2] > 0.0295) & (np.abs(c[:, 0]) < 0.008)
    assert b[edge].all()  # the front edge of the tip: a normal between sees no motion
    assert not (b & ~a).any()  # the motion test only ever removes candidates


def test_no_measured_direction_excludes_nothing() -> None:
    x = face_points((0, 1, 0))
    n = np.tile([0.0, 1.0, 0.0], (len(x), 1))
    assert FrictionCone().admits(x, n, TorqueReading(PIVOT, AXES, np.zeros(2))).all()


@pytest.mark.parametrize("kwargs", [{"friction": -0.1}, {"friction": math.nan},
                                    {"tolerance_deg": 90.0}, {"rays": 2}])  # fmt: skip
def test_bad_options(kwargs: dict) -> None:
    with pytest.raises(InvalidInputError):
        FrictionCone(**kwargs)


def test_finger_torque_axes_and_weight() -> None:
    spec = FingerSpec()
    S = spec.shape_poses[spec.DISTAL]
    # undeflected finger pointing down: the weight pulls along the axis, no torque
    down = make_pose(rotation=np.diag([1.0, -1.0, -1.0]))
    r = finger_torque([0.1, -0.05], spec.stiffness, down, S, spec.distal_mass)
    assert np.allclose(r.torque, spec.stiffness * np.array([0.1, -0.05]))
    assert np.allclose(r.pivot, [0.0, 0.0, -0.036])
    assert np.allclose(r.axes[1], [0.0, 1.0, 0.0])
    assert np.allclose(r.axes[0], [math.cos(-0.05), 0.0, math.sin(-0.05)])
    # horizontal along +x, no deflection: the measured spring torque is all weight,
    # so the contact torque is minus the weight's moment
    horizontal = make_pose(rotation=np.array([[0.0, 0, 1], [0, 1, 0], [-1, 0, 0]]))
    r = finger_torque([0.0, 0.0], spec.stiffness, horizontal, S, spec.distal_mass)
    weight_moment = 0.036 * spec.distal_mass * 9.81  # about link +y
    assert np.allclose(r.torque, [0.0, -weight_moment], atol=1e-9)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["l_block", "sphere"])
def test_in_simulation_every_set_holds_a_true_contact(name: str) -> None:
    """Ground truth (pybullet's contact points) lies in every set the model narrowed."""
    from explorer.runtime.config import parse_object

    # the probes start from the target volume, 10-40 mm out, and take a while to touch;
    # on the L-block the first contacts are the arm's stalls (12 sets in 60 s, measured),
    # whose sets the model does not narrow (no joint torque), so it runs longer
    budget = 120.0 if name == "l_block" else 60.0
    cfg = EpisodeConfig(object=parse_object(name), strategy="scripted", budget=budget)
    strategy = make_strategy(cfg.strategy)
    checked = 0
    with EpisodeRuntime(cfg) as rt:
        strategy.reset(rt.context, rt.first)
        grid, command = rt.map.grid, None
        for _ in range(round(cfg.budget / rt.options.time_step)):
            tick = rt.tick(command)
            if tick.update.opened is not None:
                s = rt.sweeper.sets[tick.update.opened]
                points = [p for _, p, _ in rt.world.sensing_contacts()]
                if points and s.size:
                    centers = grid.centers(grid.unlinear(s.voxels))
                    d = min(np.abs(centers - p).max(axis=1).min() for p in points)
                    assert d <= grid.resolution, (s.id, d)
                    checked += 1
            decision = strategy.next_command(tick, rt.sweeper)
            if decision is DONE:
                break
            command = decision
        dropped = rt.sweeper.candidates_dropped
    assert checked >= 3 and dropped > 0


def _sweeper_with_model():
    from explorer.map.voxel_map import VoxelMap
    from explorer.sweeping.sweeper import Sweeper, SweeperOptions

    vmap = VoxelMap.from_bounds(np.full(3, -0.05), np.full(3, 0.05), 0.001)
    opts = SweeperOptions(margin=0.0005, reopen_distance=None, contact_model=FrictionCone())
    return vmap, Sweeper(vmap, {"distal": LINK}, ["distal"], opts)


def test_the_sweeper_opens_sets_on_the_pushed_face_only() -> None:
    vmap, sw = _sweeper_with_model()
    u = sw.update({"distal": np.eye(4)}, True, 0.0, reading((-1.0, 0.0)))
    s = sw.sets[u.opened]
    centers = vmap.grid.centers(vmap.grid.unlinear(s.voxels))
    assert centers[:, 1].min() < -0.01  # the pushed (-y) face is in
    far = centers[centers[:, 2] > 0.0]  # away from the joint, where friction cannot help
    assert not np.any((far[:, 1] > 0.0105) & (far[:, 2] < 0.029))  # the back face is out
    assert sw.candidates_dropped > 0 and sw.model_fallbacks == 0
    # without a reading (or without the model) every candidate joins, as in Algorithm 1
    _, sw2 = _sweeper_with_model()
    u2 = sw2.update({"distal": np.eye(4)}, True, 0.0)
    assert sw2.sets[u2.opened].size > s.size and sw2.candidates_dropped == 0


def test_a_reading_no_candidate_explains_keeps_them_all() -> None:
    from explorer.map.voxel_map import State

    vmap, sw = _sweeper_with_model()
    # empty everything except the back (+y) face's shell: no candidate is on the pushed side
    g = vmap.grid
    ijk = np.argwhere(np.ones(g.shape, bool))
    c = g.centers(ijk)
    keep = (c[:, 1] > 0.0095) & (np.abs(c[:, 0]) < 0.0095) & (c[:, 2] > 0.0) & (c[:, 2] < 0.025)
    vmap.set_states(ijk[~keep], State.EMPTY)
    u = sw.update({"distal": np.eye(4)}, True, 0.0, reading((-1.0, 0.0)))
    assert sw.model_fallbacks == 1 and sw.sets[u.opened].size > 0
