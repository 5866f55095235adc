import numpy as np
import pytest

from planners.exceptions import InvalidStateError
from planners.map_view import CONTACT, EMPTY
from planners.testing import DenseMapView
from planners.validity import ValidityOptions
from robots.poses import invert, transform_points


def _states_near(start, n, scale, seed):
    return start + np.random.default_rng(seed).normal(0.0, scale, (n, 7))


def test_fast_check_equals_reference(checker, start):
    q = _states_near(start, 3000, 0.4, 0)
    fast = checker.check_states(q)
    ref = checker._check_reference(q, explain=False)[0]
    assert np.array_equal(fast, ref)
    assert 0.05 < fast.mean() < 0.95  # both outcomes exercised


def test_valid_states_keep_rigid_bodies_out_of_non_empty_voxels(planner, checker, scene, start):
    """Independent of the distance field: exact shapes, Pinocchio poses, voxel centres."""
    snap = checker.snapshot
    blocked = snap.centers(np.argwhere(snap.states != EMPTY))
    contact = snap.centers(np.argwhere(snap.states == CONTACT))
    k = planner.kinematics
    q = _states_near(start, 400, 0.25, 1)
    ok = checker.check_states(q)
    assert ok.sum() > 50
    for qi in q[ok][:80]:
        for body, T in zip(planner.geometry.bodies, k.rigid_body_poses(qi), strict=True):
            d = body.shape.signed_distance(transform_points(invert(T), blocked))
            assert d.min() > 0.0
        T = k.link_poses(qi)[k.spec.DISTAL]
        if len(contact):
            assert k.spec.distal.signed_distance(transform_points(invert(T), contact)).min() > 0


def test_motion_check_is_continuous_at_the_resolution(checker, start):
    rng = np.random.default_rng(4)
    for _ in range(20):
        q1 = start + rng.normal(0.0, 0.2, 7)
        if not checker.check_motion(start, q1):
            continue
        fine = np.linspace(0, 1, 400)[:, None]
        assert checker.check_states(start + (q1 - start) * fine).all()


def test_distal_may_enter_unexplored_but_rigid_links_may_not(planner):
    view = DenseMapView((0.3, -0.2, 0.0), (0.7, 0.2, 0.4), 0.005, fill=EMPTY)
    chk = planner.checker(view)
    q = planner.geometry
    from planners.bench import bench_start
    start = bench_start(planner)
    tip = q.distal_pose(start)[0][:3, 3]
    # an Unexplored block around the distal link only: still valid
    view.set_box(tip - 0.012, tip + np.array([0.012, 0.012, 0.0]), 0)
    assert planner.checker(view).is_valid(start)
    # the same block as Contact: invalid
    view.set_box(tip - 0.012, tip + np.array([0.012, 0.012, 0.0]), CONTACT)
    reasons = planner.checker(view).explain(start)
    assert any("Contact" in r for r in reasons)
    # an Unexplored block around the proximal link: invalid, and the link is named
    view.states[:] = EMPTY
    prox = planner.kinematics.link_poses(start)[planner.kinematics.spec.PROXIMAL][:3, 3]
    view.set_box(prox - 0.005, prox + 0.005, 0)
    reasons = planner.checker(view).explain(start)
    assert any("finger_proximal" in r for r in reasons)
    assert chk.is_valid(start)


def test_table_and_limits(planner, checker, start):
    low = start.copy()
    low[3] = planner.geometry.upper[3] + 0.1
    assert any("limits" in r for r in checker.explain(low))


def test_invalid_start_raises_with_reasons(planner, scene, goals):
    bad = np.zeros(7)  # joint 4 at 0 is outside its limits
    with pytest.raises(InvalidStateError) as err:
        planner.plan(scene, bad, goals)
    assert err.value.role == "start" and err.value.reasons


def test_options_are_validated():
    from planners.exceptions import OptionsError
    with pytest.raises(OptionsError):
        ValidityOptions(motion_resolution=0.0)


def test_an_object_box_frees_the_unexplored_space_outside_it_for_rigid_links(planner):
    from planners.bench import bench_start

    start = bench_start(planner)
    prox = planner.kinematics.link_poses(start)[planner.kinematics.spec.PROXIMAL][:3, 3]
    view = DenseMapView((0.3, -0.2, 0.0), (0.7, 0.2, 0.4), 0.005, fill=0)  # all Unexplored
    assert not planner.checker(view).is_valid(start)
    # the object known to be in a box away from the arm: the rest is free for rigid links
    far = ((0.60, 0.12, 0.0), (0.68, 0.19, 0.05))
    assert planner.checker(view, ValidityOptions(object_box=far)).is_valid(start)
    # a box around the proximal link: blocked again, and the link is named
    near = (tuple(prox - 0.02), tuple(prox + 0.02))
    reasons = planner.checker(view, ValidityOptions(object_box=near)).explain(start)
    assert any("finger_proximal" in r for r in reasons)


def test_the_checker_of_a_snapshot_is_built_once_per_options(planner, scene):
    from planners.map_view import MapSnapshot

    snap = MapSnapshot.of(scene)
    a = planner.checker(snap)
    assert planner.checker(snap, ValidityOptions()) is a  # same snapshot, equal options
    assert planner.checker(snap, ValidityOptions(rigid_cell=0.01)) is not a
    assert planner.checker(MapSnapshot.of(scene)) is not a  # another snapshot: its own fields
