"""The baseline the paper argues against: contact points from intersecting finger lines.

Section V-B of Jentoft & Howe: whisker and Self-Posture-Changeability methods
estimate a contact point as the intersection of the finger's contacting surface
at two poses against the object. "As two lines become closer to parallel, the
location of their intersection becomes increasingly sensitive to noise in the
sensor", which is why the paper prefers the volumetric (space-sweeping) method
on gently curved surfaces.

In the plane the distal link's contacting face is a line segment. Which of its
two long faces touches is known from the deflection: the object pushes the
distal link back, so the face on the side the proximal link leans towards is
the one in contact. From the recorded trace (the robot's own measurements,
never ground truth), :func:`face_lines` gives that segment for every in-contact
sample; :func:`intersection_estimates` intersects each line with the next one
of the same contact whose direction differs by at least ``min_angle``
(consecutive, suitably spaced poses), keeping only intersections that lie on
both segments (a contact must be on the finger). :func:`estimate_errors` then
measures each estimate against the true outline (for the metric only).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from explorer.exceptions import InvalidInputError
from robots.finger import FingerSpec
from robots.kinematics import FingerArmKinematics


@dataclass(frozen=True)
class FaceLines:
    """The contacting face of the distal link at each in-contact sample (plane only).

    Attributes:
        t: sample times [s] (n,).
        centre: midpoint [m] of the face segment (n, 2).
        direction: unit direction of the face (along the finger axis) (n, 2).
        half_length: half the face's length [m].
        episode: index of the contact (run of consecutive in-contact samples) (n,).
    """

    t: NDArray[np.float64]
    centre: NDArray[np.float64]
    direction: NDArray[np.float64]
    half_length: float
    episode: NDArray[np.int64]

    def __len__(self) -> int:
        return len(self.t)


def face_lines(
    trace: Mapping[str, NDArray[np.float64]],
    kinematics: FingerArmKinematics | None = None,
) -> FaceLines:
    """The distal link's contacting face for every in-contact sample of ``trace``.

    Args:
        trace: ``run_episode(..., record=True).trace``: ``t``, ``q_arm`` (n, 7),
            ``finger_angles`` (n, 2), ``in_contact`` (n,), as measured.
        kinematics: the model the poses come from (default: the default finger).

    Raises:
        InvalidInputError: the trace lacks a key or its arrays disagree in length.
    """
    for key in ("t", "q_arm", "finger_angles", "in_contact"):
        if key not in trace:
            raise InvalidInputError(f"trace has no {key!r} (has {sorted(trace)})")
    n = len(trace["t"])
    if any(len(trace[k]) != n for k in ("q_arm", "finger_angles", "in_contact")):
        raise InvalidInputError("trace arrays have different lengths")
    kin = FingerArmKinematics() if kinematics is None else kinematics
    half = kin.spec.distal.local_bounds()[1]  # half width x, y and half length z [m]
    contact = np.asarray(trace["in_contact"]) > 0.5
    starts = np.flatnonzero(contact & ~np.concatenate([[False], contact[:-1]]))
    episode = np.cumsum(np.isin(np.arange(n), starts)) - 1
    idx = np.flatnonzero(contact)
    centres, dirs = [], []
    for i in idx:
        poses = kin.link_poses(trace["q_arm"][i], trace["finger_angles"][i])
        T = poses[FingerSpec.DISTAL]
        d = _unit(T[:2, 2])
        lean = poses[FingerSpec.PROXIMAL][:2, 2]
        normal = np.array([-d[1], d[0]])  # left of the finger axis
        if normal @ lean < 0:
            normal = -normal
        # the face is at the link's half width towards the lean; in the link frame the
        # in-plane cross axis may be x or y (whichever is horizontal)
        width = half[0] if abs(T[2, 0]) < abs(T[2, 1]) else half[1]
        centres.append(T[:2, 3] + width * normal)
        dirs.append(d)
    return FaceLines(
        t=np.asarray(trace["t"])[idx],
        centre=np.asarray(centres, dtype=np.float64).reshape(-1, 2),
        direction=np.asarray(dirs, dtype=np.float64).reshape(-1, 2),
        half_length=float(half[2]),
        episode=episode[idx].astype(np.int64),
    )


def _unit(v: NDArray[np.float64]) -> NDArray[np.float64]:
    n = float(np.linalg.norm(v))
    if n == 0.0:
        raise InvalidInputError("the finger axis is vertical: not a planar pose")
    return np.asarray(v, dtype=np.float64) / n


def intersect_lines(
    p1: NDArray[np.float64], d1: NDArray[np.float64],
    p2: NDArray[np.float64], d2: NDArray[np.float64],
) -> tuple[NDArray[np.float64], float, float] | None:  # fmt: skip
    """Intersection of lines ``p1 + a d1`` and ``p2 + b d2`` in the plane.

    Returns ``(point, a, b)``, or None when the lines are parallel.
    """
    cross = d1[0] * d2[1] - d1[1] * d2[0]
    if abs(cross) < 1e-12:
        return None
    w = p2 - p1
    a = (w[0] * d2[1] - w[1] * d2[0]) / cross
    b = (w[0] * d1[1] - w[1] * d1[0]) / cross
    return p1 + a * d1, float(a), float(b)


@dataclass(frozen=True)
class Estimates:
    """Contact points estimated by line intersection.

    Attributes:
        points: estimates [m] (m, 2).
        angle: angle [rad] between the two lines of each estimate (m,).
        pairs: pairs of lines tried.
        off_segment: pairs whose intersection fell off a segment (rejected).
    """

    points: NDArray[np.float64]
    angle: NDArray[np.float64]
    pairs: int
    off_segment: int


def intersection_estimates(
    lines: FaceLines, min_angle: float = float(np.deg2rad(2.0)), tolerance: float = 0.002
) -> Estimates:
    """Intersect each face line with the next of its contact turned by ``min_angle``.

    Pairs do not overlap: after a pair (i, j) the next starts at j. An
    intersection is kept when it lies on both segments, within ``tolerance`` [m]
    beyond their ends.

    Args:
        lines: the contacting faces (:func:`face_lines`).
        min_angle: least angle [rad] between paired lines.
        tolerance: slack [m] beyond the segment ends.
    """
    pts, angles = [], []
    pairs = off = 0
    n = len(lines)
    i = 0
    limit = lines.half_length + tolerance
    while i < n - 1:
        j = i + 1
        while j < n and lines.episode[j] == lines.episode[i]:
            c = float(np.clip(lines.direction[i] @ lines.direction[j], -1.0, 1.0))
            if np.arccos(c) >= min_angle:
                break
            j += 1
        if j >= n or lines.episode[j] != lines.episode[i]:
            i = j
            continue
        pairs += 1
        hit = intersect_lines(lines.centre[i], lines.direction[i],
                              lines.centre[j], lines.direction[j])  # fmt: skip
        if hit is not None and abs(hit[1]) <= limit and abs(hit[2]) <= limit:
            pts.append(hit[0])
            angles.append(np.arccos(np.clip(lines.direction[i] @ lines.direction[j], -1, 1)))
        else:
            off += 1
        i = j
    return Estimates(np.asarray(pts, dtype=np.float64).reshape(-1, 2),
                     np.asarray(angles, dtype=np.float64), pairs, off)  # fmt: skip


def estimate_errors(
    points: NDArray[np.float64], signed_distance: Any, plane_z: float
) -> NDArray[np.float64]:
    """Distance [mm] of each estimate to the true outline (ground truth: metric only).

    Args:
        points: estimates (m, 2) [m].
        signed_distance: callable of world points (m, 3) -> signed distance [m]
            to the object's surface (e.g. ``Solid.signed_distance`` of the metrics).
        plane_z: height [m] of the plane.
    """
    if not len(points):
        return np.empty(0)
    p3 = np.column_stack([points, np.full(len(points), plane_z)])
    return 1000.0 * np.abs(np.asarray(signed_distance(p3), dtype=np.float64))


def baseline_figures(errors_mm: NDArray[np.float64], estimates: Estimates) -> dict[str, Any]:
    """The baseline's row for ``table.json`` (None where there is no estimate)."""
    have = len(errors_mm) > 0
    return {
        "contact_error_max_mm": float(errors_mm.max()) if have else None,
        "contact_error_mean_mm": float(errors_mm.mean()) if have else None,
        "contact_error_median_mm": float(np.median(errors_mm)) if have else None,
        "estimates": len(errors_mm),
        "pairs": estimates.pairs,
        "rejected_off_finger": estimates.off_segment,
    }
