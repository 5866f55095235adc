"""Motion helpers for scripted strategies: straight Cartesian lines by IK, clearance checks.

A line between two poses of the distal link is cut into closely spaced
waypoints, each solved by IK seeded with the one before, so the arm follows
the line closely (joint interpolation between far-apart configurations could
swing the arm through the object). :class:`Clearance` checks that the rigid
parts (arm and proximal link) stay outside the target volume, or inside it only
in voxels the map has emptied, and above the table, with the arm model the
planners use, which is what keeps every contact on the compliant distal link.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from planners.clearance import BoxClearance, EmptyClearance
from planners.geometry import ArmGeometry
from planners.map_view import MapSnapshot
from robots.finger import FingerSpec
from robots.kinematics import FingerArmKinematics, IkOptions

if TYPE_CHECKING:
    from explorer.strategies.probe_options import ProbeOptions


def distal_pose(kin: FingerArmKinematics, q: NDArray[np.float64]) -> NDArray[np.float64]:
    """World pose (4x4) of the distal shape frame at arm angles ``q`` [rad], finger straight."""
    return kin.link_poses(q)[FingerSpec.DISTAL]


def _corners(lo: NDArray[np.float64], hi: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                     for z in (lo[2], hi[2])])  # fmt: skip


class Clearance:
    """Keeps rigid bodies out of the target volume but for its Empty voxels, and off the table.

    A configuration is clear when every rigid body (the arm primitives and the
    proximal link) keeps ``clearance`` [m] out of the box ``lo``..``hi`` (the
    target volume: the object is somewhere inside) and above the table, tested
    exactly by the bodies' boxes (:class:`planners.clearance.BoxClearance`); or,
    once :meth:`update_map` has given it the map, when every rigid body lies in
    Empty voxels, ``empty_clearance`` [m] clear of every other voxel, and above the
    table (:class:`planners.clearance.EmptyClearance`, the sphere covers the
    planners use). Nothing of the object is known but what the map says. The
    compliant distal link is tested by its exact box corners.

    Args:
        kin: kinematics of arm and finger.
        lo, hi: corners [m] of the target volume (world).
        clearance: distance [m] the rigid bodies keep from that box and from the table.
        table_z: height [m] of the table top.
        empty_clearance: distance [m] the rigid bodies keep from non-Empty voxels.
    """

    def __init__(self, kin: FingerArmKinematics, lo: NDArray[np.float64],
                 hi: NDArray[np.float64], clearance: float, table_z: float = 0.0,
                 empty_clearance: float = 0.004) -> None:
        self.kin = kin
        self.lo, self.hi = np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)
        self.table_z = float(table_z)
        self.geometry = ArmGeometry(kin)
        self.arm = BoxClearance(self.geometry, self.lo, self.hi, clearance, table_z)
        self.empty_clearance = float(empty_clearance)
        self.empty: EmptyClearance | None = None
        d_lo, d_hi = kin.spec.distal.local_bounds()
        self._distal = _corners(d_lo, d_hi)

    def update_map(self, snapshot: MapSnapshot) -> None:
        """Let the rigid bodies into the Empty voxels of ``snapshot`` from now on."""
        self.empty = EmptyClearance(self.geometry, snapshot, self.empty_clearance,
                                    self.table_z)

    def rigid_ok(self, q: NDArray[np.float64]) -> bool:
        """Whether every rigid body keeps the clearance at ``q`` [rad]."""
        return self.arm.rigid_ok(q) or (self.empty is not None and self.empty.rigid_ok(q))

    def distal_corners(self, T: NDArray[np.float64]) -> NDArray[np.float64]:
        """World corners (8, 3) [m] of the distal link at shape pose ``T``."""
        return self._distal @ T[:3, :3].T + T[:3, 3]

    def distal_clear(self, T: NDArray[np.float64], margin: float,
                     q: NDArray[np.float64] | None = None) -> bool:
        """Whether the distal link at ``T`` is outside the target grown by ``margin`` [m].

        With ``q`` (the arm angles of ``T``) and a map, lying in Empty voxels counts too.
        """
        w = self.distal_corners(T)
        wlo, whi = w.min(axis=0), w.max(axis=0)
        if not (np.all(wlo < self.hi + margin) and np.all(self.lo - margin < whi)):
            return True
        return q is not None and self.empty is not None and self.empty.distal_ok(q)

    def distal_above_table(self, T: NDArray[np.float64], height: float) -> bool:
        """Whether every corner of the distal link at ``T`` is ``height`` [m] above the table."""
        return bool(self.distal_corners(T)[:, 2].min() >= self.table_z + height)


def interpolate(T0: NDArray[np.float64], T1: NDArray[np.float64], s: float) -> NDArray[np.float64]:
    """Pose at fraction ``s`` of the straight line (geodesic rotation) from ``T0`` to ``T1``."""
    R0, R1 = T0[:3, :3], T1[:3, :3]
    T = np.eye(4)
    T[:3, :3] = R0 @ pin.exp3(s * pin.log3(R0.T @ R1))
    T[:3, 3] = (1.0 - s) * T0[:3, 3] + s * T1[:3, 3]
    return T


#: IK along a line: from the waypoint before, no random restarts (see :func:`line_waypoints`).
_LINE_IK = IkOptions(restarts=0)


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
    solved by IK seeded with the one before (the first with ``q_seed``), without
    random restarts: a restart's solution lies on another branch, further than
    ``max_joint_step`` from the seed, and would be refused anyway (with them,
    the restarts of the few waypoints that did not converge took 80 % of the
    IK time of a default episode's probes).
    Returns None when a waypoint is unreachable or the arm would jump by more
    than ``max_joint_step`` [rad] in a joint between waypoints (a branch flip).
    """
    dist = float(np.linalg.norm(T1[:3, 3] - T0[:3, 3]))
    ang = float(np.linalg.norm(pin.log3(T0[:3, :3].T @ T1[:3, :3])))
    n = max(1, int(np.ceil(max(dist / step, ang / rot_step))))
    out = np.empty((n + 1, 7))
    q = np.asarray(q_seed, dtype=np.float64)
    for i in range(n + 1):
        ik = kin.ik(FingerSpec.DISTAL, interpolate(T0, T1, i / n), q, options=_LINE_IK)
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


def decimate(q0: NDArray[np.float64], w: NDArray[np.float64],
             chord_ok: Callable[[NDArray[np.float64], NDArray[np.float64]], bool]
             ) -> NDArray[np.float64]:
    """Fewer waypoints: skip those whose joint-space chord from ``q0`` on ``chord_ok``.

    The arm stops at every waypoint of a path that does not blend, so fewer of them
    is a much quicker transfer.
    """
    out, last, i = [], q0, 0
    while i < len(w):
        j = len(w) - 1
        while j > i and not chord_ok(last, w[j]):
            j = (i + j) // 2
        out.append(w[j])
        last, i = w[j], j + 1
    return np.asarray(out)


def sweep_moves(o: ProbeOptions, T: NDArray[np.float64], d: NDArray[np.float64]
                ) -> list[NDArray[np.float64]]:
    """Tangential moves [m] that sweep the shells of the distal link's leading faces.

    ``T``: the distal link's pose; ``d``: the approach direction; ``o.sweep``,
    ``o.trailing``: see :class:`~explorer.strategies.probe_options.ProbeOptions`.
    """
    moves = []
    R = T[:3, :3]
    for axis in range(3):
        for sign in (1.0, -1.0):
            n = sign * R[:, axis]
            if n @ d < -0.05 and not o.trailing:
                continue
            t = n - (n @ d) * d
            nt = float(np.linalg.norm(t))
            if nt < 0.25:
                continue  # the face meets the surface nearly flat
            moves.append(min(o.sweep / nt, 3.0 * o.sweep) * t / nt)
    return moves
