import math

import numpy as np
import pytest

from robots.finger import FingerSpec, FingerSpecError, deflection_angle
from robots.poses import rotation_about, transform_points


def test_threshold_force_is_well_under_one_newton():
    spec = FingerSpec()
    # F = K theta / r from J K theta = x cross F.
    expected = spec.stiffness * math.radians(15.0) / 0.066
    assert spec.tip_distance == pytest.approx(0.066)
    assert spec.threshold_tip_force == pytest.approx(expected)
    assert spec.threshold_tip_force < 0.5


def test_gravity_sag_is_under_a_quarter_of_the_threshold():
    spec = FingerSpec()
    sag = spec.distal_mass * 9.81 * spec.distal_pose[2, 3] / spec.stiffness
    assert sag < spec.contact_threshold / 4


@pytest.mark.parametrize("seed", range(3))
def test_links_never_overlap_within_joint_limits(seed):
    spec = FingerSpec()
    rng = np.random.default_rng(seed)
    pts = rng.uniform(-0.5, 0.5, size=(4000, 3)) * np.array(spec.distal.size)
    # Include the corners and edges of the distal box, where overlap would start.
    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]) * 0.5
    pts = np.vstack([pts, corners * np.array(spec.distal.size)])
    (lx, hx), (ly, hy) = spec.joint_limits
    for a in (lx, 0.0, hx):
        for b in (ly, 0.0, hy):
            R = rotation_about([1, 0, 0], a) @ rotation_about([0, 1, 0], b)
            T = np.eye(4)
            T[:3, :3] = R
            T[:3, 3] = spec.joint_offset
            in_prox = np.linalg.inv(spec.proximal_pose) @ T @ spec.distal_pose
            d = spec.proximal.signed_distance(transform_points(in_prox, pts))
            assert d.min() > 0.0, (a, b, d.min())


def test_deflection_angle_matches_rotation_angle():
    rng = np.random.default_rng(1)
    for a, b in rng.uniform(-0.5, 0.5, size=(50, 2)):
        R = rotation_about([1, 0, 0], a) @ rotation_about([0, 1, 0], b)
        angle = math.acos(np.clip((np.trace(R) - 1) / 2, -1, 1))
        assert deflection_angle([a, b]) == pytest.approx(angle, abs=1e-9)


@pytest.mark.parametrize(
    ("field", "value"),
    [("stiffness", 0.0), ("damping", -1.0), ("distal_mass", float("nan")),
     ("joint_limits", ((0.1, 0.5), (-0.5, 0.5))), ("joint_offset", (0.0, 0.0))],
)
def test_bad_specs_are_rejected_with_the_value(field, value):
    with pytest.raises(FingerSpecError, match=field):
        FingerSpec(**{field: value})


def test_spec_poses_are_frozen_copies():
    pose = np.eye(4)
    spec = FingerSpec(distal_pose=pose)
    pose[0, 3] = 1.0
    assert spec.distal_pose[0, 3] == 0.0
    with pytest.raises(ValueError):
        spec.distal_pose[0, 3] = 1.0
