"""How far the arm's rigid bodies keep from an obstacle and the table: one model for all.

The rigid bodies (the arm and the proximal finger link) are
:class:`~planners.geometry.ArmGeometry`'s sphere covers (each a superset of its
body), and the table rule is its :attr:`~planners.geometry.ArmGeometry.rigid_above_table`:
the same model the validity checker holds to the voxel map
(:mod:`planners.validity`). This module asks the same bodies about other obstacles:
an axis-aligned box known to hold the object (:class:`BoxClearance`, which the
probes keep the rigid bodies out of; each body by its oriented bounding box, exact
against a box) and any signed-distance function (:func:`rigid_gap`, by the sphere
covers, which the planar strategy scores arm configurations with).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from planners import kernels as _kernels_module
from planners.geometry import ArmGeometry
from planners.map_view import EMPTY, MapSnapshot
from planners.validity import DistanceField

_kernels: Any = _kernels_module  # numba dispatchers are untyped


class BoxClearance:
    """Whether every rigid body keeps ``clearance`` [m] out of a box and above the table.

    Each rigid body of the arm model is tested through its oriented bounding box (the
    bounds of its shape at its pose, which contain the body) against the box
    ``lo``..``hi`` grown by ``clearance`` on every side, by the separating-axis
    theorem: exact for those boxes, where a sphere cover would be loose (a body's box
    is exact for the proximal link and tight for the Panda's capped cylinders along
    the axes of the object's box, which is where the probes approach). The bodies
    the table rule checks keep their lowest corner ``clearance`` above ``table_z``.

    Args:
        geometry: the arm model (its bodies and table rule).
        lo, hi: corners [m] of the box (world).
        clearance: the gap [m] to keep.
        table_z: height [m] of the table top.
    """

    def __init__(self, geometry: ArmGeometry, lo: ArrayLike, hi: ArrayLike, clearance: float,
                 table_z: float = 0.0) -> None:
        self.geometry = geometry
        lo_a = np.asarray(lo, dtype=np.float64).reshape(3)
        hi_a = np.asarray(hi, dtype=np.float64).reshape(3)
        self.clearance = float(clearance)
        self._bodies = geometry.bodies
        bounds = [b.shape.local_bounds() for b in self._bodies]
        self._obbs = [(0.5 * (a + b), 0.5 * (b - a)) for a, b in bounds]
        self._centres = np.array([c for c, _ in self._obbs])
        self._halves = np.array([h for _, h in self._obbs])
        self._table_mask = geometry.body_above_table
        self._poser = geometry.kinematics.body_poser(self._bodies)
        # the object's box grown by the clearance, and the lowest height allowed
        self._box_centre = 0.5 * (hi_a + lo_a)
        self._box_half = 0.5 * (hi_a - lo_a) + self.clearance
        self._zmin = float(table_z) + self.clearance

    def rigid_ok(self, q: ArrayLike) -> bool:
        """Whether every rigid body keeps the clearance at arm angles ``q`` (7,) [rad].

        Compiled; :meth:`rigid_ok_reference` is its numpy twin.
        """
        poses = self._poser(q)
        return bool(_kernels.boxes_clear(poses, self._centres, self._halves, self._table_mask,
                                         self._box_centre, self._box_half, self._zmin))

    def rigid_ok_reference(self, q: ArrayLike) -> bool:
        """:meth:`rigid_ok` in numpy."""
        poses = self.geometry.kinematics.rigid_body_poses(q, self._bodies)
        for T, (centre, half), check_table in zip(poses, self._obbs, self._table_mask,
                                                  strict=True):
            R = T[:3, :3]
            c = R @ centre + T[:3, 3]
            if check_table and c[2] - float(np.abs(R[2]) @ half) < self._zmin:
                return False
            if obb_overlaps_aabb_reference(c, R, half, self._box_centre, self._box_half):
                return False
        return True


def obb_overlaps_aabb(c: ArrayLike, R: ArrayLike, h: ArrayLike, cb: ArrayLike,
                      hb: ArrayLike) -> bool:
    """Whether an oriented box meets an axis-aligned one (separating-axis test).

    Compiled; :func:`obb_overlaps_aabb_reference` is its numpy twin.
    """
    args = (np.asarray(v, dtype=np.float64) for v in (c, R, h, cb, hb))
    return bool(_kernels.obb_overlaps_aabb(*args))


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
    # the cross products of world axis i and box axis j, all nine at once
    i, j = np.arange(3)[:, None], np.arange(3)[None, :]
    i1, i2, j1, j2 = (i + 1) % 3, (i + 2) % 3, (j + 1) % 3, (j + 2) % 3
    ra = hb[i1] * A[i2, j] + hb[i2] * A[i1, j]
    rb = h[j1] * A[i, j2] + h[j2] * A[i, j1]
    return not bool(np.any(np.abs(t[i2] * R[i1, j] - t[i1] * R[i2, j]) > ra + rb))


def rigid_gap(geometry: ArmGeometry, q: ArrayLike,
              distance: Callable[[NDArray[np.float64]], NDArray[np.float64]],
              table_z: float = 0.0) -> float:
    """Smallest gap [m] between the rigid bodies at ``q`` (7,) [rad] and an obstacle or the table.

    Args:
        geometry: the arm's covers.
        q: arm angles [rad].
        distance: distance [m] (n,) of world points (n, 3) to the obstacle (a
            signed distance is fine: negative inside).
        table_z: height [m] of the table top (the table rule applies).
    """
    c = geometry.rigid.world(geometry.joint_frames(np.asarray(q, dtype=np.float64)[None]))[0]
    r = geometry.rigid.radius
    to_object = distance(c) - r
    above = geometry.rigid_above_table
    to_table = c[above, 2] - r[above] - table_z
    return float(min(to_object.min(), to_table.min(initial=np.inf)))


class EmptyClearance:
    """Whether the rigid bodies (and the distal link) stay in Empty voxels of a map.

    The rule of :mod:`planners.validity` for rigid links, for single
    configurations: every sphere of a body's cover keeps ``clearance`` [m] from
    every voxel of the target volume that is not Empty (space outside the target
    volume is free: the object is inside it), bounded below through the pooled
    distance field of :class:`planners.validity.DistanceField`. The bodies the table
    rule checks keep ``clearance`` above ``table_z`` too. Empty voxels stay Empty
    (the sweeper never takes one back), so a configuration passed on an older
    snapshot stays passed.

    Args:
        geometry: the arm model (sphere covers, table rule).
        snapshot: the map of this check.
        clearance: the gap [m] to keep from non-Empty voxels and the table.
        table_z: height [m] of the table top.
        cell: cell edge [m] the blocked voxels are pooled into (rounded up to voxels).
    """

    def __init__(self, geometry: ArmGeometry, snapshot: MapSnapshot, clearance: float,
                 table_z: float = 0.0, cell: float = 0.002) -> None:
        self.geometry = geometry
        self.clearance = float(clearance)
        self.field = DistanceField.of(snapshot, snapshot.states != EMPTY,
                                      max(cell, snapshot.resolution))
        self._rigid_need = geometry.rigid.radius + self.clearance
        self._distal_need = geometry.distal.radius + self.clearance
        self._above = geometry.rigid_above_table
        self._zmin = float(table_z) + self.clearance

    def rigid_ok(self, q: ArrayLike) -> bool:
        """Whether every rigid body at ``q`` (7,) [rad] is in Empty space, clear of the table."""
        g = self.geometry
        c = g.rigid.world(g.joint_frames(np.asarray(q, dtype=np.float64).reshape(1, 7)))[0]
        if np.any(c[self._above, 2] - self._rigid_need[self._above] < self._zmin):
            return False
        return bool(np.all(self.field.lower_bound(c) > self._rigid_need))

    def distal_ok(self, q: ArrayLike) -> bool:
        """Whether the distal link at ``q`` (7,) [rad], straight, is in Empty space."""
        g = self.geometry
        c = g.distal.world(g.joint_frames(np.asarray(q, dtype=np.float64).reshape(1, 7)))[0]
        return bool(np.all(self.field.lower_bound(c) > self._distal_need))
