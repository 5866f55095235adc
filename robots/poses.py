"""Rigid transforms as 4x4 homogeneous matrices, with validation."""

from __future__ import annotations

import numba as nb
import numpy as np
from numpy.typing import ArrayLike, NDArray

from robots.exceptions import InvalidPoseError

#: Largest accepted deviation of ``R.T @ R`` from the identity (max abs entry).
ORTHONORMAL_TOLERANCE = 1e-6


def as_pose(pose: ArrayLike, name: str = "pose") -> NDArray[np.float64]:
    """Return ``pose`` as a validated, private float64 4x4 rigid transform.

    Args:
        pose: 4x4 homogeneous matrix, rotation in the top-left 3x3 block and
            translation in [m] in the last column.
        name: what to call the pose in error messages.

    Raises:
        InvalidPoseError: the pose is not 4x4, not finite, its rotation is not
            orthonormal with determinant +1, or its last row is not (0, 0, 0, 1).
    """
    try:
        T = np.array(pose, dtype=np.float64, copy=True)
    except (TypeError, ValueError) as exc:
        raise InvalidPoseError(f"{name}: not a numeric 4x4 matrix ({exc})") from exc
    if T.shape != (4, 4):
        raise InvalidPoseError(f"{name}: expected shape (4, 4), got {T.shape}")
    if not np.all(np.isfinite(T)):
        raise InvalidPoseError(f"{name}: contains NaN or infinite entries")
    R = T[:3, :3]
    deviation = float(np.max(np.abs(R.T @ R - np.eye(3))))
    if deviation > ORTHONORMAL_TOLERANCE:
        raise InvalidPoseError(
            f"{name}: rotation is not orthonormal (max |R^T R - I| = {deviation:.3g} "
            f"> {ORTHONORMAL_TOLERANCE:g})"
        )
    if np.linalg.det(R) < 0.0:
        raise InvalidPoseError(f"{name}: rotation is a reflection (det < 0)")
    if not np.array_equal(T[3], np.array([0.0, 0.0, 0.0, 1.0])):
        raise InvalidPoseError(f"{name}: last row must be (0, 0, 0, 1), got {T[3].tolist()}")
    return T


def make_pose(rotation: ArrayLike | None = None, translation: ArrayLike = (0, 0, 0)) -> NDArray:
    """Build a 4x4 transform from a 3x3 rotation (identity if None) and a translation [m]."""
    T = np.eye(4)
    if rotation is not None:
        T[:3, :3] = np.asarray(rotation, dtype=np.float64)
    T[:3, 3] = np.asarray(translation, dtype=np.float64)
    return T


def rotation_about(axis: ArrayLike, angle: float) -> NDArray[np.float64]:
    """Rotation matrix for ``angle`` [rad] about the unit vector ``axis`` (Rodrigues)."""
    a = np.asarray(axis, dtype=np.float64)
    a = a / np.linalg.norm(a)
    K = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
    return np.eye(3) + np.sin(angle) * K + (1.0 - np.cos(angle)) * (K @ K)


def random_rotation(rng: np.random.Generator) -> NDArray[np.float64]:
    """Uniformly distributed random rotation matrix (from a random unit quaternion)."""
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    w, x, y, z = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def transform_points(T: NDArray, points: NDArray) -> NDArray[np.float64]:
    """Apply transform ``T`` (4x4) to ``points`` (n, 3)."""
    return points @ T[:3, :3].T + T[:3, 3]


def invert(T: NDArray) -> NDArray[np.float64]:
    """Inverse of a rigid transform."""
    Ti = np.eye(4)
    Ti[:3, :3] = T[:3, :3].T
    Ti[:3, 3] = -T[:3, :3].T @ T[:3, 3]
    return Ti


@nb.njit(cache=True)
def _pose_status(T):
    for i in range(4):
        for j in range(4):
            if not np.isfinite(T[i, j]):
                return 1
    for i in range(3):
        for j in range(3):
            d = T[0, i] * T[0, j] + T[1, i] * T[1, j] + T[2, i] * T[2, j]
            if abs(d - (1.0 if i == j else 0.0)) > ORTHONORMAL_TOLERANCE:
                return 1
    det = (
        T[0, 0] * (T[1, 1] * T[2, 2] - T[1, 2] * T[2, 1])
        - T[0, 1] * (T[1, 0] * T[2, 2] - T[1, 2] * T[2, 0])
        + T[0, 2] * (T[1, 0] * T[2, 1] - T[1, 1] * T[2, 0])
    )
    if det < 0.0:
        return 1
    if T[3, 0] != 0.0 or T[3, 1] != 0.0 or T[3, 2] != 0.0 or T[3, 3] != 1.0:
        return 1
    return 0


def as_pose_fast(pose: ArrayLike, name: str = "pose") -> NDArray[np.float64]:
    """Like :func:`as_pose` but without a copy when ``pose`` is already a valid float64 4x4.

    For hot loops: the caller must not mutate the returned array while it is in use.
    """
    if (
        isinstance(pose, np.ndarray)
        and pose.shape == (4, 4)
        and pose.dtype == np.float64
        and pose.flags.c_contiguous
        and _pose_status(pose) == 0
    ):
        return pose
    return as_pose(pose, name)
