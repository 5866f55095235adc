"""Motion helpers for scripted strategies: straight Cartesian lines by IK, clearance checks.

A line between two poses of the distal link is cut into closely spaced
waypoints, each solved by IK seeded with the one before, so the arm follows
the line closely (joint interpolation between far-apart configurations could
swing the arm through the object). :class:`Clearance` checks that the rigid
parts (arm and proximal link) stay outside a box around the object and above
the table, which is what keeps every contact on the compliant distal link.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba as nb
import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from robots.finger import FingerSpec
from robots.kinematics import FingerArmKinematics


def distal_pose(kin: FingerArmKinematics, q: NDArray[np.float64]) -> NDArray[np.float64]:
    """World pose (4x4) of the distal shape frame at arm angles ``q`` [rad], finger straight."""
    return kin.link_poses(q)[FingerSpec.DISTAL]


def _corners(lo: NDArray[np.float64], hi: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                     for z in (lo[2], hi[2])])  # fmt: skip


@dataclass(frozen=True)
class Clearance:
    """Keeps rigid bodies out of ``[lo - clearance, hi + clearance]`` and above the table.

    Each rigid body (arm primitives and the proximal link) is tested through
    the axis-aligned bounds of its shape's bounding box at its pose, which
    contain the body: conservative.

    Attributes:
        kin: kinematics of arm and finger.
        lo, hi: corners [m] of the box that holds the object (world).
        clearance: distance [m] the rigid bodies keep from that box and from the table.
        table_z: height [m] of the table top.
    """

    kin: FingerArmKinematics
    lo: NDArray[np.float64]
    hi: NDArray[np.float64]
    clearance: float
    table_z: float = 0.0

    def __post_init__(self) -> None:
        bodies = self.kin.rigid_bodies()
        bounds = [b.shape.local_bounds() for b in bodies]
        object.__setattr__(self, "_bodies", bodies)
        object.__setattr__(self, "_obbs", [(0.5 * (lo + hi), 0.5 * (hi - lo)) for lo, hi in bounds])
        # Bodies of the base stand on the table: only bodies of the moving chain from
        # panda_link3 on are held above it.
        object.__setattr__(self, "_table_checked", [
            b.link not in ("panda_link0", "panda_link1", "panda_link2") for b in bodies])
        object.__setattr__(self, "_centres", np.array([c for c, _ in self._obbs]))  # type: ignore[attr-defined]
        object.__setattr__(self, "_halves", np.array([h for _, h in self._obbs]))  # type: ignore[attr-defined]
        object.__setattr__(self, "_table_mask", np.array(self._table_checked))  # type: ignore[attr-defined]
        # the object's box grown by the clearance, and the lowest height allowed
        object.__setattr__(self, "_box_centre", 0.5 * (self.hi + self.lo))
        object.__setattr__(self, "_box_half", 0.5 * (self.hi - self.lo) + self.clearance)
        object.__setattr__(self, "_zmin", self.table_z + self.clearance)
        d_lo, d_hi = self.kin.spec.distal.local_bounds()
        object.__setattr__(self, "_distal", _corners(d_lo, d_hi))

    def rigid_ok(self, q: NDArray[np.float64]) -> bool:
        """Whether every rigid body keeps the clearance at ``q`` [rad].

        Each body is its shape's bounding box at its pose (an oriented box,
        which contains the body), tested against the grown object box and the
        table by the separating-axis theorem.
        """
        poses = np.asarray(self.kin.rigid_body_poses(q, self._bodies))  # type: ignore[attr-defined]
        return bool(_bodies_clear(poses, self._centres, self._halves,  # type: ignore[attr-defined]
                                  self._table_mask, self._box_centre,  # type: ignore[attr-defined]
                                  self._box_half, self._zmin))  # type: ignore[attr-defined]

    def rigid_ok_reference(self, q: NDArray[np.float64]) -> bool:
        """Numpy twin of :meth:`rigid_ok`."""
        poses = self.kin.rigid_body_poses(q, self._bodies)  # type: ignore[attr-defined]
        centre_box, half_box = self._box_centre, self._box_half  # type: ignore[attr-defined]
        zmin = self._zmin  # type: ignore[attr-defined]
        for T, (centre, half), check_table in zip(
            poses, self._obbs, self._table_checked, strict=True  # type: ignore[attr-defined]
        ):
            R = T[:3, :3]
            c = R @ centre + T[:3, 3]
            if check_table and c[2] - float(np.abs(R[2]) @ half) < zmin:
                return False
            if obb_overlaps_aabb_reference(c, R, half, centre_box, half_box):
                return False
        return True

    def distal_corners(self, T: NDArray[np.float64]) -> NDArray[np.float64]:
        """World corners (8, 3) [m] of the distal link at shape pose ``T``."""
        return self._distal @ T[:3, :3].T + T[:3, 3]  # type: ignore[attr-defined]

    def distal_clear(self, T: NDArray[np.float64], margin: float) -> bool:
        """Whether the distal link at ``T`` is outside the object box grown by ``margin`` [m]."""
        w = self.distal_corners(T)
        wlo, whi = w.min(axis=0), w.max(axis=0)
        return not (np.all(wlo < self.hi + margin) and np.all(self.lo - margin < whi))

    def distal_above_table(self, T: NDArray[np.float64], height: float) -> bool:
        """Whether every corner of the distal link at ``T`` is ``height`` [m] above the table."""
        return bool(self.distal_corners(T)[:, 2].min() >= self.table_z + height)


@nb.njit(cache=True)
def _obb_overlaps_aabb(c, R, h, cb, hb):  # pragma: no cover - compiled
    t0, t1, t2 = c[0] - cb[0], c[1] - cb[1], c[2] - cb[2]
    t = (t0, t1, t2)
    A = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            A[i, j] = abs(R[i, j]) + 1e-12
    for i in range(3):  # world axes
        if abs(t[i]) > hb[i] + A[i, 0] * h[0] + A[i, 1] * h[1] + A[i, 2] * h[2]:
            return False
    for j in range(3):  # the box's axes
        tr = t0 * R[0, j] + t1 * R[1, j] + t2 * R[2, j]
        if abs(tr) > hb[0] * A[0, j] + hb[1] * A[1, j] + hb[2] * A[2, j] + h[j]:
            return False
    for i in range(3):  # cross products of world axis i and box axis j
        for j in range(3):
            i1, i2 = (i + 1) % 3, (i + 2) % 3
            j1, j2 = (j + 1) % 3, (j + 2) % 3
            ra = hb[i1] * A[i2, j] + hb[i2] * A[i1, j]
            rb = h[j1] * A[i, j2] + h[j2] * A[i, j1]
            if abs(t[i2] * R[i1, j] - t[i1] * R[i2, j]) > ra + rb:
                return False
    return True


@nb.njit(cache=True)
def _bodies_clear(poses, centres, halves, table_mask, cb, hb, zmin):  # pragma: no cover
    """Every oriented body box above ``zmin`` (where masked) and clear of the box."""
    c = np.empty(3)
    R = np.empty((3, 3))
    for b in range(poses.shape[0]):
        for i in range(3):
            for j in range(3):
                R[i, j] = poses[b, i, j]
            c[i] = (poses[b, i, 0] * centres[b, 0] + poses[b, i, 1] * centres[b, 1]
                    + poses[b, i, 2] * centres[b, 2] + poses[b, i, 3])
        if table_mask[b]:
            down = (abs(R[2, 0]) * halves[b, 0] + abs(R[2, 1]) * halves[b, 1]
                    + abs(R[2, 2]) * halves[b, 2])
            if c[2] - down < zmin:
                return False
        if _obb_overlaps_aabb(c, R, halves[b], cb, hb):
            return False
    return True


def obb_overlaps_aabb(
    c: NDArray[np.float64], R: NDArray[np.float64], h: NDArray[np.float64],
    cb: NDArray[np.float64], hb: NDArray[np.float64],
) -> bool:
    """Whether an oriented box meets an axis-aligned one (separating-axis test).

    Compiled; :func:`obb_overlaps_aabb_reference` is its numpy twin.
    """
    return bool(_obb_overlaps_aabb(
        np.asarray(c, dtype=np.float64), np.asarray(R, dtype=np.float64),
        np.asarray(h, dtype=np.float64), np.asarray(cb, dtype=np.float64),
        np.asarray(hb, dtype=np.float64)))  # fmt: skip


def obb_overlaps_aabb_reference(
    c: NDArray[np.float64], R: NDArray[np.float64], h: NDArray[np.float64],
    cb: NDArray[np.float64], hb: NDArray[np.float64],
) -> bool:
    """Whether an oriented box meets an axis-aligned one (separating-axis test).

    The oriented box has centre ``c`` [m], axes the columns of ``R`` and half
    sizes ``h`` [m]; the axis-aligned box centre ``cb`` and half sizes ``hb`` [m].
    """
    t = c - cb
    A = np.abs(R) + 1e-12
    if np.any(np.abs(t) > hb + A @ h):  # world axes
        return False
    if np.any(np.abs(t @ R) > hb @ A + h):  # the box's axes
        return False
    for i in range(3):  # cross products of world axis i and box axis j
        for j in range(3):
            i1, i2 = (i + 1) % 3, (i + 2) % 3
            j1, j2 = (j + 1) % 3, (j + 2) % 3
            ra = hb[i1] * A[i2, j] + hb[i2] * A[i1, j]
            rb = h[j1] * A[i, j2] + h[j2] * A[i, j1]
            if abs(t[i2] * R[i1, j] - t[i1] * R[i2, j]) > ra + rb:
                return False
    return True


def interpolate(T0: NDArray[np.float64], T1: NDArray[np.float64], s: float) -> NDArray[np.float64]:
    """Pose at fraction ``s`` of the straight line (geodesic rotation) from ``T0`` to ``T1``."""
    R0, R1 = T0[:3, :3], T1[:3, :3]
    T = np.eye(4)
    T[:3, :3] = R0 @ pin.exp3(s * pin.log3(R0.T @ R1))
    T[:3, 3] = (1.0 - s) * T0[:3, 3] + s * T1[:3, 3]
    return T


def line_waypoints(
    kin: FingerArmKinematics,
    T0: NDArray[np.float64],
    T1: NDArray[np.float64],
    q_seed: NDArray[np.float64],
    step: float,
    rot_step: float = 0.05,
    max_joint_step: float = 0.15,
) -> NDArray[np.float64] | None:
    """Arm waypoints (n, 7) [rad] along the straight line from ``T0`` to ``T1`` (distal link).

    Waypoints are at most ``step`` [m] and ``rot_step`` [rad] apart; each is
    solved by IK seeded with the one before (the first with ``q_seed``).
    Returns None when a waypoint is unreachable or the arm would jump by more
    than ``max_joint_step`` [rad] in a joint between waypoints (a branch flip).
    """
    dist = float(np.linalg.norm(T1[:3, 3] - T0[:3, 3]))
    ang = float(np.linalg.norm(pin.log3(T0[:3, :3].T @ T1[:3, :3])))
    n = max(1, int(np.ceil(max(dist / step, ang / rot_step))))
    out = np.empty((n + 1, 7))
    q = np.asarray(q_seed, dtype=np.float64)
    for i in range(n + 1):
        ik = kin.ik(FingerSpec.DISTAL, interpolate(T0, T1, i / n), q)
        if not ik.success or float(np.max(np.abs(ik.q - q))) > (
            max_joint_step if i else 4.0 * max_joint_step
        ):
            return None
        q = ik.q
        out[i] = q
    return out


def path_length(waypoints: NDArray[np.float64]) -> float:
    """Sum of the largest joint change [rad] over the segments of ``waypoints``."""
    if len(waypoints) < 2:
        return 0.0
    return float(np.sum(np.max(np.abs(np.diff(waypoints, axis=0)), axis=1)))
