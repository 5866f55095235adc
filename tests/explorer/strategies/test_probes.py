"""The guarded-probe executor without a simulator: scripted ticks, real kinematics."""

from __future__ import annotations

import numpy as np
import pytest

from explorer.runtime.strategy import StrategyContext, Tick
from explorer.strategies.motions import distal_pose
from explorer.strategies.probe_options import ProbeOptions
from explorer.strategies.probes import ProbeExecutor
from explorer.strategies.sites import Site, Variant
from explorer.sweeping.sweeper import UpdateResult
from robots.finger import FingerSpec, deflection_angle
from robots.kinematics import READY_Q, FingerArmKinematics
from sim.control import JointPath, PathFollower
from sim.observation import Observation

QUIET = UpdateResult(0, None, (), ())


@pytest.fixture(scope="module")
def kin() -> FingerArmKinematics:
    return FingerArmKinematics(FingerSpec())


def _start(kin: FingerArmKinematics) -> tuple[ProbeExecutor, list, np.ndarray]:
    """An executor with a probe planned onto the top of a target in front; its segments."""
    q0 = np.array(READY_Q)
    lo, hi = np.array([0.44, -0.05, 0.0]), np.array([0.56, 0.05, 0.11])
    ctx = StrategyContext(kinematics=kin, finger=kin.spec, target_lo=lo, target_hi=hi,
                          q_lower=kin.lower, q_upper=kin.upper, time_step=1 / 240,
                          max_joint_velocity=0.3, rng=np.random.default_rng(0))
    ex = ProbeExecutor(ProbeOptions(sweep=0.0))
    ex.reset(ctx, Observation(0.0, q0, np.zeros(2)), lo, hi)
    site = Site(p=np.array([0.5, 0.0, hi[2]]), d=np.array([0.0, 0.0, -1.0]), top=True)
    plan = ex.plan_probe(site, Variant(0.0, 0.0))
    assert plan is not None and plan[-1].kind == "approach"
    return ex, plan, q0


def _tick(t: float, q: np.ndarray, angles: tuple[float, float], contact: bool,
          done: bool = False) -> Tick:
    return Tick(Observation(t, np.asarray(q, float), np.asarray(angles, float)), contact, QUIET,
                done)


def _to_contact(ex: ProbeExecutor, plan: list, q0: np.ndarray, angles: tuple[float, float]
                ) -> tuple[np.ndarray, JointPath]:
    """Run the transfer, then touch a third of the way along the approach; the back-off."""
    plans = [list(plan)]
    first = ex.next_command(_tick(0.0, q0, (0.0, 0.0), False, done=True),
                            lambda: plans.pop() if plans else None)
    assert isinstance(first, JointPath)
    for _ in range(len(plan) - 1):  # the rest of the transfer, then the approach
        assert ex.next_command(_tick(0.1, q0, (0.0, 0.0), False, done=True), lambda: None)
    approach = plan[-1].waypoints
    q = approach[len(approach) // 3]
    back = ex.next_command(_tick(0.2, q, angles, True), lambda: None)
    assert isinstance(back, JointPath)
    return q, back


def _caught(ex: ProbeExecutor, plan: list, q0: np.ndarray, axis: int
            ) -> tuple[np.ndarray, np.ndarray, JointPath]:
    """Touch with the finger bent about ``axis``; backing off, the bend eases, then grows."""
    def bent(a: float) -> tuple[float, float]:
        return (a, 0.0) if axis == 0 else (0.0, a)

    q, _ = _to_contact(ex, plan, q0, bent(0.26))  # 15 deg, loaded, at the contact
    assert ex.next_command(_tick(0.21, q, bent(0.25), True), lambda: None) is None
    assert ex.next_command(_tick(0.22, q, bent(0.28), True), lambda: None) is None
    caught = np.array(bent(0.31))  # grown past the least by more than strain (0.05)
    path = ex.next_command(_tick(0.23, q, tuple(caught), True), lambda: None)
    assert isinstance(path, JointPath)
    assert ex.complies == 1
    return q, caught, path


def test_a_back_off_that_bends_the_finger_further_follows_the_finger(kin) -> None:
    ex, plan, q0 = _start(kin)
    q, caught, path = _caught(ex, plan, q0, axis=1)
    # the comply move ends where the undeflected distal link lies on the deflected one
    T_def = kin.link_poses(q, caught)[FingerSpec.DISTAL]
    T_end = distal_pose(kin, path.waypoints[-1])
    assert np.allclose(T_end[:3, 3], T_def[:3, 3], atol=1e-4)
    assert np.allclose(T_end[:3, :3], T_def[:3, :3], atol=1e-3)
    # then back to the probe's start
    assert ex.next_command(_tick(0.3, path.waypoints[-1], (0.0, 0.0), False, done=True),
                           lambda: None) is not None
    assert np.allclose(distal_pose(kin, ex.q_ref), ex.probe_frame[0], atol=1e-4)


def test_where_the_arm_may_not_turn_so_it_shifts_the_finger_by_the_tips_deflection(kin) -> None:
    # bent about x, turning the finger onto the deflected link would bring the
    # proximal link within its clearance of the target (no voxel is Empty here)
    ex, plan, q0 = _start(kin)
    q, caught, path = _caught(ex, plan, q0, axis=0)
    T_now, T_end = distal_pose(kin, q), distal_pose(kin, path.waypoints[-1])
    T_def = kin.link_poses(q, caught)[FingerSpec.DISTAL]
    tip = np.array([0.0, 0.0, kin.spec.tip_distance - kin.spec.distal_pose[2, 3], 1.0])
    assert np.allclose(T_end[:3, :3], T_now[:3, :3], atol=1e-3)
    assert np.allclose(T_end @ tip, T_def @ tip, atol=1e-4)
    assert np.linalg.norm((T_def @ tip - T_now @ tip)[:3]) > 0.01


@pytest.mark.parametrize(("angles", "contact"), [
    ((0.30, 0.0), False),  # grown as much, but the detector sees no contact
    ((0.29, 0.0), True),  # in contact, grown less than strain
])
def test_a_back_off_goes_on_when_the_finger_is_not_caught(kin, angles, contact) -> None:
    ex, plan, q0 = _start(kin)
    q, _ = _to_contact(ex, plan, q0, (0.25, 0.0))
    assert deflection_angle(angles) > deflection_angle((0.25, 0.0))
    assert ex.next_command(_tick(0.21, q, angles, contact), lambda: None) is None
    assert ex.complies == 0


@pytest.mark.parametrize("limit", [1, 2])
def test_following_the_finger_stops_at_comply_limit(kin, limit) -> None:
    ex, plan, q0 = _start(kin)
    q, _ = _to_contact(ex, plan, q0, (0.0, 0.26))
    ex.options = ProbeOptions(sweep=0.0, comply_limit=limit)
    assert isinstance(ex.next_command(_tick(0.21, q, (0.0, 0.32), True), lambda: None), JointPath)
    # the retreat after the comply catches again: followed again only under the limit
    q1 = ex.q_ref
    assert ex.next_command(_tick(0.3, q1, (0.0, 0.0), False, done=True), lambda: None)
    again = ex.next_command(_tick(0.31, q1, (0.0, 0.06), True), lambda: None)
    # followed again under the limit; at it, released (below), never dragged on
    assert isinstance(again, JointPath)
    assert ex.complies == min(limit, 2)
    assert ex.releases == (1 if limit == 1 else 0)


def test_a_finger_caught_past_comply_limit_is_released_not_dragged(kin) -> None:
    # measured before: with the follows used up, a retreat dragged the caught finger
    # from 6 to 29 degrees (onto its stop: a rigid collision)
    ex, plan, q0 = _start(kin)
    q, _ = _to_contact(ex, plan, q0, (0.0, 0.26))
    ex.options = ProbeOptions(sweep=0.0, comply_limit=1)
    assert isinstance(ex.next_command(_tick(0.21, q, (0.0, 0.32), True), lambda: None), JointPath)
    q1 = ex.q_ref
    assert ex.next_command(_tick(0.3, q1, (0.0, 0.0), False, done=True), lambda: None)
    caught = np.array((0.0, 0.06))
    release = ex.next_command(_tick(0.31, q1, tuple(caught), True), lambda: None)
    assert isinstance(release, JointPath)
    assert (ex.complies, ex.releases) == (1, 1)
    # it unloads the joint where the link is, and the probe's way back is dropped
    T_def = kin.link_poses(q1, caught)[FingerSpec.DISTAL]
    assert np.allclose(distal_pose(kin, release.waypoints[-1])[:3, 3], T_def[:3, 3], atol=1e-4)
    # still in contact and bending during the release: it is not interrupted
    mid = release.waypoints[len(release.waypoints) // 2]
    assert ex.next_command(_tick(0.32, mid, (0.0, 0.2), True), lambda: None) is None
    # once it ends the next probe is asked for, from where the arm is
    asked = []
    ex.next_command(_tick(0.5, release.waypoints[-1], (0.0, 0.0), False, done=True),
                    lambda: asked.append(True))
    assert asked == [True]


def _approach_started(kin) -> tuple[ProbeExecutor, float, PathFollower]:
    """An executor whose guarded approach was just sent, run by an arm that tracks exactly.

    Returns the executor, the time [s] and the arm's reference.
    """
    ex, plan, q0 = _start(kin)
    plans = [list(plan)]
    ref = PathFollower(q0)
    t = 0.0
    while ex._current is None or ex._current.kind != "approach":
        t += 1 / 240
        q, _ = ref.reference(t - 1 / 240)
        path = ex.next_command(_tick(t, q, (0.0, 0.0), False, done=ref.done(t - 1 / 240)),
                               lambda: plans.pop() if plans else None)
        if path is not None:
            ref.set_path(path, t, kin.lower, kin.upper)
        assert t < 30.0
    return ex, t, ref


@pytest.mark.parametrize("stalled", [True, False])
def test_an_approach_stops_on_either_contact_channel_and_counts_stalls(kin, stalled) -> None:
    ex, t, ref = _approach_started(kin)
    q, _ = ref.reference(t)
    for _ in range(5):  # the approach runs while nothing is sensed
        t += 1 / 240
        assert ex.next_command(_tick(t, q, (0.0, 0.0), False), lambda: None) is None
    tick = Tick(Observation(t + 1 / 240, q, np.zeros(2)), True, QUIET, False, stalled)
    out = ex.next_command(tick, lambda: None)
    assert isinstance(out, JointPath) and ex.touched
    assert ex.stalls == int(stalled)


def test_an_approach_the_arm_follows_runs_to_its_end(kin) -> None:
    ex, t, ref = _approach_started(kin)
    for _ in range(2400):
        t += 1 / 240
        q, _ = ref.reference(t - 1 / 240)  # tracking one step behind
        done = ref.done(t - 1 / 240)
        out = ex.next_command(_tick(t, q, (0.0, 0.0), False, done), lambda: None)
        if done:
            break
        assert out is None
    else:
        pytest.fail("the approach never ended")
    assert ex.stalls == 0 and not ex.touched


@pytest.mark.parametrize("past, clipped", [(5e-5, True), (0.01, False)])
def test_a_motion_from_a_noisy_reading_past_a_joint_limit_starts_on_the_limit(
        kin, past, clipped) -> None:
    ex, plan, q0 = _start(kin)
    plans = [list(plan)]
    ex.next_command(_tick(0.0, q0, (0.0, 0.0), False, done=True),
                    lambda: plans.pop() if plans else None)
    for _ in range(len(plan) - 1):
        ex.next_command(_tick(0.1, q0, (0.0, 0.0), False, done=True), lambda: None)
    q = plan[-1].waypoints[len(plan[-1].waypoints) // 3].copy()
    q[6] = kin.lower[6] - past  # the reading of an arm resting on joint 7's limit
    back = ex.next_command(_tick(0.2, q, (0.26, 0.0), True), lambda: None)
    assert isinstance(back, JointPath)
    inside = bool(np.all(back.waypoints >= kin.lower) and np.all(back.waypoints <= kin.upper))
    assert inside == clipped
    if clipped:
        assert back.waypoints[0][6] == kin.lower[6]
        PathFollower(q0).set_path(back, 0.0, kin.lower, kin.upper)  # the world takes it


def test_no_motion_is_commanded_faster_than_the_arm_may_turn(kin) -> None:
    from explorer.strategies.probe_options import ARM_VELOCITY_LIMIT

    # the constant is the URDF's slowest joint limit, as the kinematics read it
    assert ARM_VELOCITY_LIMIT == pytest.approx(float(np.min(kin.model.velocityLimit[:7])))
    for name in ("max_velocity", "approach_velocity"):
        ProbeOptions(**{name: ARM_VELOCITY_LIMIT})  # at the limit: accepted
        with pytest.raises(ValueError, match=f"{name} must be at most the arm's joint speed"):
            ProbeOptions(**{name: ARM_VELOCITY_LIMIT * 1.01})


@pytest.mark.parametrize(("bend", "kind"), [(0.0, ""), (0.05, ""), (0.1, "retrace")])
def test_an_approach_that_ended_bent_under_the_threshold_retraces_slowly(
        kin, bend, kind) -> None:
    # measured on gen:extrusion:100: an approach pinched the finger between two faces
    # (9 degrees, under the detector's 15); its way back caught it, and the moves that
    # followed it let the link sink 0.52 mm unsensed
    ex, _, q0 = _start(kin)
    ex.options = ProbeOptions(sweep=0.0, max_velocity=1.0)
    ex.reset(ex.ctx, Observation(0.0, q0, np.zeros(2)), ex.lo, ex.hi)
    site = Site(p=np.array([0.5, 0.0, ex.hi[2]]), d=np.array([0.0, 0.0, -1.0]), top=True)
    plan = ex.plan_probe(site, Variant(0.0, 0.0))
    assert plan is not None
    plans = [list(plan)]
    ex.next_command(_tick(0.0, q0, (0.0, 0.0), False, done=True),
                    lambda: plans.pop() if plans else None)
    for _ in range(len(plan) - 1):
        ex.next_command(_tick(0.1, q0, (0.0, 0.0), False, done=True), lambda: None)
    assert ex._current.kind == "approach"
    end = plan[-1].waypoints[-1]
    back = ex.next_command(_tick(0.2, end, (bend, 0.0), False, done=True), lambda: None)
    assert isinstance(back, JointPath)
    assert np.allclose(back.waypoints[::-1], plan[-1].waypoints)  # the way it came
    assert ex._current.kind == kind
    assert back.max_velocity == pytest.approx(ex.v_slow if kind else ex.v_fast)
    if kind:  # bending further on the way back is not followed as a catch
        mid = back.waypoints[len(back.waypoints) // 2]
        assert ex.next_command(_tick(0.3, mid, (bend + 0.1, 0.0), True), lambda: None) is None
