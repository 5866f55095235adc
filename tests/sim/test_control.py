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
