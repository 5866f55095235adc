"""How far the arm's rigid bodies keep from an obstacle and the table: one model for all.

The rigid bodies (the arm and the proximal finger link) are
:class:`~planners.geometry.ArmGeometry`'s sphere covers (each a superset of its
body), and the table rule is its :attr:`~planners.geometry.ArmGeometry.rigid_above_table`:
the same model the validity checker holds to the voxel map
(:mod:`planners.validity`). This module asks it about other obstacles: an
axis-aligned box known to hold the object (:class:`BoxClearance`, which the
scripted probes keep the rigid bodies out of) and any signed-distance function
(:func:`rigid_gap`, which the planar strategy scores arm configurations with).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from planners import kernels as _kernels_module
from planners.geometry import ArmGeometry

_kernels: Any = _kernels_module  # numba dispatchers are untyped
_NO_FIELD = (np.zeros(3), 1.0, np.zeros((1, 1, 1)))


class BoxClearance:
    """Whether every rigid body keeps ``clearance`` [m] from a box and from the table.

    A sphere of the cover is clear when its centre is farther than its radius plus
    ``clearance`` from the box ``lo``..``hi`` [m], and (for the spheres the table rule
    checks) its lowest point at least ``clearance`` above ``table_z`` [m].

    Args:
        geometry: the arm's covers.
        lo, hi: corners [m] of the box (world).
        clearance: the gap [m] to keep.
        table_z: height [m] of the table top.
    """

    def __init__(self, geometry: ArmGeometry, lo: ArrayLike, hi: ArrayLike, clearance: float,
                 table_z: float = 0.0) -> None:
        self.geometry = geometry
        self.box = np.ascontiguousarray([np.asarray(lo, dtype=np.float64).reshape(3),
                                         np.asarray(hi, dtype=np.float64).reshape(3)])
        self.clearance = float(clearance)
        self.table_z = float(table_z)
        self._need = np.ascontiguousarray(geometry.rigid.radius + self.clearance)

    def rigid_ok(self, q: ArrayLike) -> bool:
        """Whether every rigid body keeps the clearance at arm angles ``q`` (7,) [rad].

        Compiled; :meth:`rigid_ok_reference` is its numpy twin.
        """
        g = self.geometry
        frames = np.ascontiguousarray(g.joint_frames(np.asarray(q, dtype=np.float64)[None]))
        ok = np.ones(1, dtype=bool)
        _kernels.spheres_clear(frames, g.rigid.joint, g.rigid.center, self._need,
                               g.rigid_above_table, self.table_z, *_NO_FIELD, self.box, ok)
        return bool(ok[0])

    def rigid_ok_reference(self, q: ArrayLike) -> bool:
        """:meth:`rigid_ok` in numpy."""
        g = self.geometry
        c = g.rigid.world(g.joint_frames_reference(np.asarray(q, dtype=np.float64)[None]))[0]
        lo, hi = self.box
        d = np.linalg.norm(np.maximum(np.maximum(lo - c, c - hi), 0.0), axis=1)
        table = (c[:, 2] - self._need >= self.table_z) | ~g.rigid_above_table
        return bool(np.all(d > self._need) and np.all(table))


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
