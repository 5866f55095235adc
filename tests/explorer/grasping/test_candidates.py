"""Hand poses on antipodal pairs, and the candidate's orientation as a quaternion."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from explorer.grasping import (
    GraspCandidate,
    GraspOptions,
    SurfacePoint,
    approach_frames,
    hand_poses,
    quaternion_xyzw,
)
from robots.hand import panda_hand_geometry
from robots.poses import random_rotation, rotation_about


def _matrix(q: tuple[float, float, float, float]) -> np.ndarray:
    """Rotation matrix of a unit quaternion (x, y, z, w), written out."""
    x, y, z, w = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def _rotations() -> list[np.ndarray]:
    rng = np.random.default_rng(0)
    out = [random_rotation(rng) for _ in range(200)]
    # half turns (w = 0) and near half turns, where the trace is -1 and the sign is a choice
    for axis in [*np.eye(3).tolist(), [1.0, 1.0, 0.0], [0.3, -0.5, 0.8]]:
        for angle in (np.pi, np.pi - 1e-9, -np.pi + 1e-9, 0.0, 1e-9):
            out.append(rotation_about(axis, angle))
    return out


def test_quaternion_is_unit_with_w_nonnegative_and_gives_the_rotation_back():
    for R in _rotations():
        q = quaternion_xyzw(R)
        assert len(q) == 4 and all(isinstance(v, float) for v in q)
        assert abs(np.linalg.norm(q) - 1.0) < 1e-12
        assert q[3] >= 0.0
        np.testing.assert_allclose(_matrix(q), R, rtol=0, atol=1e-12)
    assert quaternion_xyzw(np.eye(3)) == (0.0, 0.0, 0.0, 1.0)


def _pair(gap: float, tilt: float = 0.0) -> list[SurfacePoint]:
    """Two surface points ``gap`` [m] apart along y, normals facing away (one tilted [rad])."""
    n = rotation_about([0, 0, 1], tilt) @ np.array([0.0, 1.0, 0.0])
    return [SurfacePoint(0, (0.5, -gap / 2, 0.05), (0.0, -1.0, 0.0), 4),
            SurfacePoint(1, (0.5, gap / 2, 0.05), tuple(n), 4)]


def test_hand_poses_close_along_the_pair_line_with_the_contacts_on_the_pads():
    geo = panda_hand_geometry()
    opt = GraspOptions()
    poses = list(hand_poses(_pair(0.04), opt, geo))
    assert len(poses) == len(opt.approach_angles) * len(opt.depth_offsets)
    pad = geo.pad_half
    for p in poses:
        np.testing.assert_allclose(p.rotation.T @ p.rotation, np.eye(3), atol=1e-12)
        np.testing.assert_allclose(p.rotation[:, 1], [0.0, 1.0, 0.0], atol=1e-12)
        assert p.width == pytest.approx(0.04 + 2 * opt.jaw_clearance)
        assert p.antipodality == pytest.approx(1.0) and 0.0 <= p.centring <= 1.0
        off = (np.array([[0.5, -0.02, 0.05], [0.5, 0.02, 0.05]]) - p.tcp) @ p.rotation
        assert np.all(np.abs(off[:, 0]) <= pad[0]) and np.all(np.abs(off[:, 2]) <= pad[2])


def test_pairs_too_wide_or_outside_the_friction_cone_give_no_pose():
    geo = panda_hand_geometry()
    opt = GraspOptions()
    rejected: dict[str, int] = {}
    assert list(hand_poses(_pair(0.07), opt, geo, rejected)) == []
    assert rejected == {"too wide": 1}
    assert list(hand_poses(_pair(0.04, tilt=np.deg2rad(30)), opt, geo)) == []
    assert list(hand_poses(_pair(0.04, tilt=np.deg2rad(20)), opt, geo))


def test_no_top_or_side_approach_for_a_vertical_closing_axis():
    assert approach_frames(np.array([0.0, 0.0, 1.0]), [0.0]) == []
    (R,) = approach_frames(np.array([1.0, 0.0, 0.0]), [0.0])
    np.testing.assert_allclose(R[:, 2], [0.0, 0.0, -1.0], atol=1e-15)  # straight down


def test_hand_origin_lies_the_tcp_distance_behind_the_grasp_centre():
    c = GraspCandidate((0.5, 0.0, 0.1), quaternion_xyzw(np.diag([1.0, -1.0, -1.0])), 0.05, 1.0,
                       "", (0, 1), 0.034, (0.0, 0.0, -1.0), (0.0, -1.0, 0.0))
    np.testing.assert_allclose(c.hand_origin(), [0.5, 0.0, 0.1 + 0.1034], atol=1e-12)
    np.testing.assert_allclose(c.rotation, np.diag([1.0, -1.0, -1.0]), atol=1e-15)
    assert dataclasses.replace(c, checked_voxels=3).to_json()["checked_voxels"] == 3
