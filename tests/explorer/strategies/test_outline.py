"""The planar outline: contact poses that put the finger's face on the guide's outline."""

from __future__ import annotations

import numpy as np
import pytest

from explorer.evaluation.reproduce import OBJECTS, PLANE_Z
from explorer.exceptions import InvalidInputError
from explorer.strategies.outline import ContactPose, PlanarOptions, PlanarOutline
from robots.finger import FingerSpec


@pytest.mark.parametrize("roll", range(4))
@pytest.mark.parametrize("alpha, s_face", [(0.0, 0.0), (0.3, 0.0), (0.0, 0.02)])
def test_contact_pose_puts_the_face_point_on_the_contact(roll, alpha, s_face):
    s = PlanarOutline(PlanarOptions(), FingerSpec())
    n = np.array([0.0, -1.0])
    cp = ContactPose(np.array([0.5, -0.02]), n, np.array([1.0, 0.0]), alpha, s_face)
    T = s.distal_pose(cp, roll)
    R, p = T[:3, :3], T[:3, 3]
    assert p[2] == pytest.approx(PLANE_Z)
    assert abs(R[2, 2]) < 1e-12  # finger axis horizontal
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    # the point of the object-side face at s from the tip is the contact
    local = np.array([0.0, 0.0, 0.03 - s_face])
    d = R[:, 2]
    m = np.array([-(np.sin(alpha) * cp.t + np.cos(alpha) * n)[0],
                  -(np.sin(alpha) * cp.t + np.cos(alpha) * n)[1], 0.0])  # fmt: skip
    touching = p + R @ local + 0.01 * m
    np.testing.assert_allclose(touching[:2], cp.c, atol=1e-12)
    # the finger axis tilts into the surface by alpha
    assert float(-(d[:2] @ n)) == pytest.approx(np.sin(alpha), abs=1e-12)
    # the undeflected (proximal) axis leans further into the object
    a = s.finger_angles(cp, roll)
    Rp = R @ (_rx(-a[0]) @ _ry(-a[1]))
    assert float(-(Rp[:2, 2] @ n)) > float(-(d[:2] @ n))


def _rx(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _ry(b: float) -> np.ndarray:
    c, s = np.cos(b), np.sin(b)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def test_passes_cover_the_whole_outline():
    for guide in (OBJECTS["block"][1], OBJECTS["cylinder"][1]):
        s = PlanarOutline(PlanarOptions(guide=guide), FingerSpec())
        pts = np.concatenate([np.array([cp.c for cp in alts[0]]) for alts in s.passes()])
        centre = np.asarray(guide["center"])
        ang = np.sort(np.degrees(np.arctan2(*(pts - centre).T[::-1])))
        assert np.max(np.diff(ang)) < 10.0 and ang[0] < -170 and ang[-1] > 170


def test_the_guide_is_copied_and_checked():
    guide = {"kind": "circle", "center": [0.5, 0.0], "radius": 0.02}
    o = PlanarOptions(guide=guide)
    guide["radius"] = 1.0
    assert o.guide["radius"] == 0.02
    with pytest.raises(InvalidInputError, match="guide"):
        PlanarOptions(guide={"kind": "triangle"})
