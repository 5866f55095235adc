import numpy as np

from planners.goals import KINDS, GoalOptions, candidate_poses, goal_configurations


def test_candidates_of_every_kind(planner, checker):
    poses = candidate_poses(checker.snapshot, planner.kinematics.spec.distal, GoalOptions())
    assert {p.kind for p in poses} == set(KINDS)
    distal = planner.kinematics.spec.distal
    for p in poses:  # the target voxel centre lies inside the distal link
        local = np.linalg.inv(p.pose) @ np.append(p.target, 1.0)
        assert distal.signed_distance(local[:3])[0] < 0.0


def test_goal_configurations_reach_their_poses_and_are_valid(planner, checker, start):
    g = goal_configurations(planner.kinematics, checker, start, GoalOptions(seed=5))
    assert len(g.q) > 0 and len(g.q) == len(g.poses) and g.tried >= len(g.q)
    assert checker.check_states(g.q).all()
    k = planner.kinematics
    for q, pose in zip(g.q, g.poses, strict=True):
        T = k.link_poses(q)[k.spec.DISTAL]
        assert np.linalg.norm(T[:3, 3] - pose.pose[:3, 3]) < 1e-3


def test_goals_are_seeded(planner, checker, start):
    a = goal_configurations(planner.kinematics, checker, start, GoalOptions(seed=9))
    b = goal_configurations(planner.kinematics, checker, start, GoalOptions(seed=9))
    np.testing.assert_array_equal(a.q, b.q)
