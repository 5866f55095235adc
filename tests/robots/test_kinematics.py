import numpy as np
import pinocchio as pin
import pybullet as pb
import pytest

from robots.finger import FingerSpec
from robots.kinematics import FingerArmKinematics, IkOptions
from robots.poses import make_pose


@pytest.fixture(scope="module")
def kin():
    return FingerArmKinematics()


def _random_config(kin, rng):
    return rng.uniform(kin.lower, kin.upper), rng.uniform(kin.finger_lower, kin.finger_upper)


def test_pinocchio_agrees_with_pybullet_on_every_finger_link(kin):
    client = pb.connect(pb.DIRECT)
    try:
        body = pb.loadURDF(str(kin.urdf_path), useFixedBase=True, physicsClientId=client,
                           flags=pb.URDF_IGNORE_VISUAL_SHAPES)
        info = [pb.getJointInfo(body, i, physicsClientId=client)
                for i in range(pb.getNumJoints(body, physicsClientId=client))]
        index = {row[12].decode(): row[0] for row in info}
        movable = [row[0] for row in info if row[2] == pb.JOINT_REVOLUTE]
        rng = np.random.default_rng(0)
        for _ in range(100):
            q, f = _random_config(kin, rng)
            for j, v in zip(movable, [*q, *f], strict=True):
                pb.resetJointState(body, j, v, physicsClientId=client)
            poses = kin.link_poses(q, f)
            for link, shape_pose in kin.spec.shape_poses.items():
                s = pb.getLinkState(body, index[link], computeForwardKinematics=True,
                                    physicsClientId=client)
                R = np.array(pb.getMatrixFromQuaternion(s[5])).reshape(3, 3)
                T = make_pose(R, s[4]) @ shape_pose
                assert np.abs(T[:3, 3] - poses[link][:3, 3]).max() < 1e-6
                dR = T[:3, :3].T @ poses[link][:3, :3]
                assert np.linalg.norm(pin.log3(dR)) < 1e-6
    finally:
        pb.disconnect(client)


@pytest.mark.parametrize("link", [FingerSpec.PROXIMAL, FingerSpec.DISTAL])
def test_jacobian_matches_finite_differences(kin, link):
    rng = np.random.default_rng(1)
    eps = 1e-6
    for _ in range(10):
        q, f = _random_config(kin, rng)
        J = kin.frame_jacobian(link, q, f)
        x0 = np.concatenate([q, f])
        T0 = kin.link_poses(q, f)[link]
        for i in range(9):
            x = x0.copy()
            x[i] += eps
            T1 = kin.link_poses(x[:7], x[7:])[link]
            v = (T1[:3, 3] - T0[:3, 3]) / eps
            w = pin.log3(T1[:3, :3] @ T0[:3, :3].T) / eps
            np.testing.assert_allclose(J[:3, i], v, atol=1e-5)
            np.testing.assert_allclose(J[3:, i], w, atol=1e-5)


def test_link_poses_returns_fresh_arrays(kin):
    q = np.zeros(7)
    a = kin.link_poses(q)[FingerSpec.DISTAL]
    a[0, 3] = 99.0
    assert kin.link_poses(q)[FingerSpec.DISTAL][0, 3] != 99.0


def test_ik_reaches_reachable_targets_within_limits(kin):
    rng = np.random.default_rng(2)
    for _ in range(10):
        q, f = _random_config(kin, rng)
        target = kin.link_poses(q, f)[FingerSpec.DISTAL]
        seed = np.clip(q + rng.normal(scale=0.3, size=7), kin.lower, kin.upper)
        res = kin.ik(FingerSpec.DISTAL, target, seed, f)
        assert res.success
        assert np.all(res.q >= kin.lower) and np.all(res.q <= kin.upper)
        reached = kin.link_poses(res.q, f)[FingerSpec.DISTAL]
        assert np.linalg.norm(reached[:3, 3] - target[:3, 3]) < 1e-5


def test_ik_reports_unreachable_targets_honestly(kin):
    target = make_pose(translation=(2.0, 0.0, 0.5))
    res = kin.ik(FingerSpec.DISTAL, target, np.zeros(7), options=IkOptions(restarts=2))
    assert not res.success
    assert res.position_error > 0.5
    assert np.all(res.q >= kin.lower) and np.all(res.q <= kin.upper)


def test_position_error_bound_holds_for_random_perturbations(kin):
    rng = np.random.default_rng(3)
    da, df = 1e-3, 1e-2
    bound = kin.position_error_bound(da, df)
    for _ in range(200):
        q, f = _random_config(kin, rng)
        dq = rng.choice([-da, da], size=7)
        dfa = rng.choice([-df, df], size=2)
        for link, shape in kin.spec.shapes.items():
            lo, hi = shape.local_bounds()
            pts = rng.uniform(lo, hi, size=(20, 3))
            pts_h = np.c_[pts, np.ones(len(pts))]
            a = (kin.link_poses(q, f)[link] @ pts_h.T)[:3]
            b = (kin.link_poses(q + dq, f + dfa)[link] @ pts_h.T)[:3]
            assert np.linalg.norm(a - b, axis=0).max() <= bound[link]


def test_rigid_bodies_cover_every_arm_link(kin):
    bodies = kin.rigid_bodies()
    links = {b.link for b in bodies}
    assert {f"panda_link{i}" for i in range(8)} <= links
    assert FingerSpec.PROXIMAL in links
    poses = kin.rigid_body_poses(np.zeros(7), bodies)
    assert len(poses) == len(bodies)


def test_body_poser_gives_each_frame_times_body_pose_bit_for_bit(kin):
    bodies = kin.rigid_bodies()
    poser = kin.body_poser(bodies)
    rng = np.random.default_rng(4)
    for _ in range(20):
        q = rng.uniform(kin.lower, kin.upper)
        frames = kin.frame_poses(q)
        stack = poser(q)
        assert stack.shape == (len(bodies), 4, 4)
        for b, T in zip(bodies, stack, strict=True):
            np.testing.assert_array_equal(T, frames[b.link] @ b.pose)
    assert kin.body_poser([])(np.zeros(7)).shape == (0, 4, 4)
