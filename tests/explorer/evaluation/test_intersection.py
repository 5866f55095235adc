"""The line-intersection baseline on synthetic lines with known answers."""

from __future__ import annotations

import numpy as np
import pytest

from explorer.evaluation.intersection import (
    FaceLines,
    baseline_figures,
    estimate_errors,
    face_lines,
    intersect_lines,
    intersection_estimates,
)
from explorer.evaluation.solids import Solid
from explorer.exceptions import InvalidInputError
from robots.finger import FingerSpec
from robots.kinematics import READY_Q, FingerArmKinematics
from robots.shapes import Box, Cylinder


def _lines(centres, directions, half_length=0.03, episode=None) -> FaceLines:
    c = np.asarray(centres, dtype=float)
    d = np.asarray(directions, dtype=float)
    d = d / np.linalg.norm(d, axis=1, keepdims=True)
    ep = np.zeros(len(c), np.int64) if episode is None else np.asarray(episode)
    return FaceLines(np.arange(len(c), dtype=float), c, d, half_length, ep)


def test_intersect_lines_known_point_and_parallel():
    hit = intersect_lines(np.array([0.0, 0.0]), np.array([1.0, 0.0]),
                          np.array([2.0, -1.0]), np.array([0.0, 1.0]))  # fmt: skip
    assert hit is not None
    p, a, b = hit
    np.testing.assert_allclose(p, [2.0, 0.0], atol=1e-15)
    assert a == pytest.approx(2.0) and b == pytest.approx(1.0)
    assert intersect_lines(np.zeros(2), np.array([1.0, 1.0]),
                           np.array([0.0, 1.0]), np.array([2.0, 2.0])) is None  # fmt: skip


def test_lines_pivoting_about_a_point_find_it_exactly():
    pivot = np.array([0.5, 0.02])
    angles = np.deg2rad(np.linspace(0.0, 30.0, 61))
    d = np.column_stack([np.cos(angles), np.sin(angles)])
    centres = pivot - 0.01 * d  # the pivot is 10 mm ahead of each segment's middle
    est = intersection_estimates(_lines(centres, d), min_angle=np.deg2rad(2.0))
    assert len(est.points) == est.pairs >= 10
    np.testing.assert_allclose(est.points, np.broadcast_to(pivot, est.points.shape), atol=1e-12)
    assert np.all(est.angle >= np.deg2rad(2.0) - 1e-12)


def test_tangents_of_a_circle_meet_just_outside_it():
    # consecutive tangents turned by da meet at r / cos(da / 2) from the centre
    r, da = 0.025, np.deg2rad(3.0)
    th = np.arange(0.0, np.deg2rad(90.0), da)
    n = np.column_stack([np.cos(th), np.sin(th)])
    t = np.column_stack([-np.sin(th), np.cos(th)])
    est = intersection_estimates(_lines(r * n, t), min_angle=0.9 * da)
    rho = np.linalg.norm(est.points, axis=1)
    np.testing.assert_allclose(rho, r / np.cos(da / 2), rtol=1e-9)


def test_pairs_do_not_cross_contacts_and_off_finger_hits_are_rejected():
    d = np.array([[1.0, 0.0], [np.cos(0.1), np.sin(0.1)]])
    # same lines in two different contacts: no pair at all
    est = intersection_estimates(_lines(np.zeros((2, 2)), d, episode=[0, 1]))
    assert est.pairs == 0 and len(est.points) == 0
    # lines meeting 0.5 m away from a 60 mm segment are not a contact on the finger
    far = np.array([[0.0, 0.0], [0.0, 0.05]])
    est = intersection_estimates(_lines(far, d))
    assert est.pairs == 1 and est.off_segment == 1 and len(est.points) == 0


def test_intersection_is_sensitive_to_noise_when_lines_are_nearly_parallel():
    """The paper's argument (V-B): the same angle noise hurts more at small angles."""
    rng = np.random.default_rng(0)
    r = 0.2  # a gently curved surface
    th = np.deg2rad(np.linspace(0.0, 20.0, 401))
    n = np.column_stack([np.cos(th), np.sin(th)])
    t = np.column_stack([-np.sin(th), np.cos(th)])
    # the tracker's 0.5 mm position error, across the finger
    lines = _lines((r + 0.0005 * rng.uniform(-1, 1, (len(th), 1))) * n, t, half_length=0.5)
    circle = Solid(Cylinder(r, 1.0), np.eye(4))

    def err(min_deg: float) -> float:
        est = intersection_estimates(lines, min_angle=np.deg2rad(min_deg), tolerance=1.0)
        return float(np.median(estimate_errors(est.points, circle.signed_distance, 0.0)))

    assert err(0.5) > 3.0 * err(5.0)


def test_estimate_errors_and_figures():
    box = Solid(Box((0.06, 0.04, 0.16)), np.eye(4))
    pts = np.array([[0.03, 0.0], [0.0, 0.021], [0.01, 0.0]])
    e = estimate_errors(pts, box.signed_distance, 0.0)
    np.testing.assert_allclose(e, [0.0, 1.0, 20.0], atol=1e-9)
    est = intersection_estimates(_lines(np.zeros((1, 2)), [[1.0, 0.0]]))
    row = baseline_figures(np.empty(0), est)
    assert row["contact_error_max_mm"] is None and row["estimates"] == 0


def test_face_lines_take_the_face_the_proximal_link_leans_to():
    kin = FingerArmKinematics()
    q = np.array(READY_Q)
    angles = np.array([[0.3, 0.0], [-0.3, 0.0], [0.3, 0.0]])
    trace = {"t": np.arange(3.0), "q_arm": np.tile(q, (3, 1)), "finger_angles": angles,
             "in_contact": np.array([1.0, 1.0, 0.0])}  # fmt: skip
    lines = face_lines(trace, kin)
    assert len(lines) == 2 and lines.half_length == pytest.approx(0.03)
    for k in range(2):
        poses = kin.link_poses(q, angles[k])
        T = poses[FingerSpec.DISTAL]
        lean = poses[FingerSpec.PROXIMAL][:2, 2]
        side = lines.centre[k] - T[:2, 3]
        assert np.linalg.norm(side) == pytest.approx(0.01, abs=1e-9)
        assert side @ lean > 0
    assert not np.allclose(lines.centre[0], lines.centre[1])
    with pytest.raises(InvalidInputError):
        face_lines({"t": np.zeros(1)}, kin)
