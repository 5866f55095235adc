import itertools

import numpy as np

from robots.kinematics import READY_Q
from sim.control import JointPath, PathFollower

Q0 = np.array(READY_Q)
LO, HI = np.full(7, -3.0), np.full(7, 3.0)
PATH = JointPath(np.array([Q0 + 0.2, Q0 - 0.1, Q0]), max_velocity=0.3)


def _fresh(t):
    follower = PathFollower(Q0)
    follower.set_path(PATH, 0.0, LO, HI)
    return follower.reference_lists(t)  # searched from the first segment


def test_resumed_segment_search_matches_a_fresh_one_in_any_time_order():
    follower = PathFollower(Q0)
    follower.set_path(PATH, 0.0, LO, HI)
    rng = np.random.default_rng(1)
    times = np.concatenate([np.linspace(0.0, 6.0, 300), rng.uniform(0.0, 6.0, 100)])
    for t in times.tolist():  # forwards, then jumping back and forth
        q, qd = follower.reference(t)
        assert (q.tolist(), qd.tolist()) == _fresh(t)
        assert np.all(np.abs(qd) <= 0.3 + 1e-12)
    assert follower.reference(100.0)[0].tolist() == Q0.tolist()


def test_a_setpoint_streams_its_velocity_for_one_tick_then_holds() -> None:
    from sim.control import JointSetpoint

    dt = 1 / 240
    follower = PathFollower(Q0)
    qd = np.full(7, 0.1)
    follower.set_setpoint(JointSetpoint(Q0 + qd * dt, qd), 0.0, dt, LO, HI)
    q, v = follower.reference(dt)  # the step the command was sent for
    assert np.allclose(q, Q0 + qd * dt) and np.allclose(v, qd)
    q, v = follower.reference(2 * dt)  # no new command: at rest there
    assert np.allclose(q, Q0 + qd * dt) and not v.any()
    assert follower.done(dt)
    # a path after a stream starts from the streamed reference
    follower.set_path(JointPath(Q0), 2 * dt, LO, HI)
    assert np.allclose(follower.reference(2 * dt)[0], Q0 + qd * dt)


def test_bad_setpoints_are_rejected() -> None:
    import pytest

    from sim.control import JointSetpoint
    from sim.exceptions import CommandError

    with pytest.raises(CommandError, match="7 finite"):
        JointSetpoint(np.zeros(6))
    with pytest.raises(CommandError, match="7 finite"):
        JointSetpoint(Q0, np.full(7, np.nan))
    with pytest.raises(CommandError, match="exceeds max_velocity"):
        JointSetpoint(Q0, np.full(7, 0.5), max_velocity=0.3)
    follower = PathFollower(Q0)
    with pytest.raises(CommandError, match="jumps"):  # 0.01 rad in a 1/240 s tick: 2.4 rad/s
        follower.set_setpoint(JointSetpoint(Q0 + 0.01), 0.0, 1 / 240, LO, HI)
    with pytest.raises(CommandError, match="outside"):
        follower.set_setpoint(JointSetpoint(np.clip(Q0, -2.0, 2.0)), 0.0, 1 / 240,
                              np.full(7, -1.0), np.full(7, 1.0))


def _on_polyline(q: np.ndarray, w: np.ndarray) -> float:
    """Distance [rad] from ``q`` to the polyline through the rows of ``w``."""
    best = np.inf
    for a, b in itertools.pairwise(w):
        d = b - a
        s = np.clip((q - a) @ d / max(float(d @ d), 1e-300), 0.0, 1.0)
        best = min(best, float(np.linalg.norm(q - (a + s * d))))
    return best


def test_a_blend_path_keeps_the_path_and_its_limits_and_stops_only_at_its_end() -> None:
    rng = np.random.default_rng(3)
    w = Q0 + np.cumsum(rng.uniform(-0.01, 0.02, (25, 7)), axis=0)  # a dense, bent line
    timing = {}
    for blend in (False, True):
        f = PathFollower(Q0)
        f.set_path(JointPath(w, max_velocity=0.3, max_acceleration=2.0, blend=blend), 0.0,
                   LO, HI)
        dt = 1 / 960
        t = np.arange(0.0, 20.0, dt)
        qs, qds = map(np.array, zip(*[f.reference(x) for x in t.tolist()], strict=True))
        done = int(np.argmax([f.done(x) for x in t.tolist()]))
        timing[blend] = t[done]
        assert np.allclose(qs[done:], w[-1]) and not qds[done + 1:].any()
        assert np.all(np.abs(qds) <= 0.3 + 1e-9)
        path = np.vstack([Q0, w])
        assert max(_on_polyline(q, path) for q in qs[::7]) < 1e-9
        # the velocity is the position's derivative (a central difference), but where a
        # blend turns at a waypoint (there the direction changes within one sample)
        fd = (qs[2:] - qs[:-2]) / (2 * dt)
        off = np.max(np.abs(fd - qds[1:-1]), axis=1) > 0.02
        assert off.sum() <= (2 * len(w) if blend else 0), off.sum()
        if blend:  # at speed through the waypoints: never at rest before the end
            speed = np.max(np.abs(qds[1:done - 1]), axis=1)
            assert speed.min() > 0.0
    assert timing[True] < 0.5 * timing[False], timing


def test_a_blend_path_that_goes_nowhere_ends_at_once() -> None:
    f = PathFollower(Q0)
    f.set_path(JointPath(np.array([Q0, Q0]), blend=True), 1.0, LO, HI)
    assert f.done(1.0) and np.allclose(f.reference(1.0)[0], Q0)


def test_a_blend_path_answers_any_time_order_as_a_fresh_follower() -> None:
    w = np.array([Q0 + 0.05, Q0 + 0.1, Q0 - 0.05, Q0])
    path = JointPath(w, max_velocity=0.3, blend=True)
    follower = PathFollower(Q0)
    follower.set_path(path, 0.0, LO, HI)
    rng = np.random.default_rng(2)
    for t in np.concatenate([np.linspace(0.0, 3.0, 200), rng.uniform(0.0, 3.0, 100)]).tolist():
        fresh = PathFollower(Q0)
        fresh.set_path(path, 0.0, LO, HI)
        q, qd = follower.reference_lists(t)
        assert (q, qd) == fresh.reference_lists(t)
