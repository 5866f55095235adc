"""Regions of space a grasp needs free, and the checker that tests them against a map.

Step 3 of grasp planning (:class:`explorer.io.free_space.FreeSpace`), each region
tested on every voxel that may overlap it (voxel centres within the region grown
by half a voxel diagonal): the palm and fingers at the open width swept along the
approach from ``approach_distance`` back, and each finger's closing sweep from
the open width to ``stop_margin`` short of the contacts. Inside the target
volume every such voxel must be Empty. Outside it the map knows nothing; the
target volume is by construction the region that holds the object (the vision
system's box), so space outside it above the table is free under that prior
(``free_outside_target``); parts must then clear the table top by
``table_clearance``. With ``free_outside_target=False`` the whole hand must lie
in Empty voxels.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from explorer.grasping.options import GraspOptions
from explorer.io.free_space import FreeSpace
from robots.hand import PandaHandGeometry

_SQRT3_2 = 0.8660254037844386


class RegionChecker:
    """Tests hand-frame boxes at a hand pose against the known-free space.

    The map's free space is read once through :meth:`FreeSpace.is_free` at
    every voxel centre; a box is then tested column by column (voxel columns
    along z, prefix sums of the not-free voxels), which tests exactly the voxels
    whose centres lie in the box grown by half a voxel diagonal.

    Args:
        free: the map's free space.
        options: the table and the prior outside the target volume.
    """

    def __init__(self, free: FreeSpace, options: GraspOptions) -> None:
        self.free = free
        self.options = options
        g = free.map.grid
        self._grid = g
        self._lo = g.origin_array
        self._hi = g.upper
        self._res = g.resolution
        nx, ny, nz = g.shape
        zc = self._lo[2] + (np.arange(nz) + 0.5) * self._res
        blocked = np.empty(g.shape, dtype=np.int32)
        for i in range(nx):  # one x slab at a time keeps the point arrays small
            xs = self._lo[0] + (i + 0.5) * self._res
            ys = self._lo[1] + (np.arange(ny) + 0.5) * self._res
            pts = np.stack(np.broadcast_arrays(xs, ys[:, None], zc[None, :]), axis=-1)
            blocked[i] = ~free.is_free(pts.reshape(-1, 3)).reshape(ny, nz)
        self._prefix = np.zeros((nx, ny, nz + 1), dtype=np.int32)
        np.cumsum(blocked, axis=2, out=self._prefix[:, :, 1:])

    def _columns(self, R: NDArray, p: NDArray, center: NDArray, half: NDArray
                 ) -> tuple[NDArray, NDArray, NDArray, NDArray]:
        """Columns (i, j) and voxel ranges k_lo..k_hi (inclusive) inside the grown box."""
        g = self._grid
        H = half + self._res * _SQRT3_2
        cw = R @ center + p
        ext = np.abs(R) @ H
        lo = np.maximum(g.index_of(cw - ext)[0], 0)
        hi = np.minimum(g.index_of(cw + ext)[0] + 1, np.asarray(g.shape))
        if np.any(hi <= lo):
            e = np.empty(0, np.int64)
            return e, e, e, e
        gi, gj = np.meshgrid(np.arange(lo[0], hi[0]), np.arange(lo[1], hi[1]), indexing="ij")
        ii, jj = gi.ravel(), gj.ravel()
        xy = np.stack([self._lo[0] + (ii + 0.5) * self._res, self._lo[1] + (jj + 0.5) * self._res,
                       np.zeros(len(ii))], axis=1)
        A = (xy - p) @ R - center  # local coordinates at z = 0; they move by b per unit z
        b = R[2, :]
        zlo = np.full(len(ii), -np.inf)
        zhi = np.full(len(ii), np.inf)
        for a in range(3):
            if abs(b[a]) < 1e-12:
                out = np.abs(A[:, a]) > H[a]
                zlo[out], zhi[out] = np.inf, -np.inf
                continue
            t1 = (-H[a] - A[:, a]) / b[a]
            t2 = (H[a] - A[:, a]) / b[a]
            zlo = np.maximum(zlo, np.minimum(t1, t2))
            zhi = np.minimum(zhi, np.maximum(t1, t2))
        nz = g.shape[2]
        with np.errstate(invalid="ignore"):
            klo = np.clip(np.ceil((zlo - self._lo[2]) / self._res - 0.5), 0, nz)
            khi = np.clip(np.floor((zhi - self._lo[2]) / self._res - 0.5), -1, nz - 1)
        ok = np.isfinite(zlo) & np.isfinite(zhi) & (khi >= klo)
        return ii[ok], jj[ok], klo[ok].astype(np.int64), khi[ok].astype(np.int64)

    def box_voxels(self, R: NDArray, p: NDArray, center: NDArray, half: NDArray) -> NDArray:
        """Indices (n, 3) of every grid voxel that may overlap a box at hand pose ``R``, ``p``.

        The box is ``center``, ``half`` [m] in the hand frame.
        """
        ii, jj, klo, khi = self._columns(R, p, center, half)
        n = khi - klo + 1
        k = np.repeat(klo - np.cumsum(n) + n, n) + np.arange(int(n.sum()))
        return np.stack([np.repeat(ii, n), np.repeat(jj, n), k], axis=1)

    def check(self, R: NDArray, p: NDArray, center: NDArray, half: NDArray) -> tuple[str, int]:
        """``("", n)`` if the box is free (``n`` voxels tested), else the failing reason."""
        corners = (np.array(np.meshgrid(*[[-1.0, 1.0]] * 3)).reshape(3, -1).T * half + center)
        world = corners @ R.T + p
        outside = np.any(world < self._lo) or np.any(world > self._hi)
        if outside:
            if not self.options.free_outside_target:
                return "outside target volume", 0
            if world[:, 2].min() < self.options.table_height + self.options.table_clearance:
                return "below table clearance", 0
        ii, jj, klo, khi = self._columns(R, p, center, half)
        n = int(np.sum(khi - klo + 1))
        if n and np.any(self._prefix[ii, jj, khi + 1] - self._prefix[ii, jj, klo]):
            return "not free", n
        return "", n


def _swept(center: NDArray, half: NDArray, axis: int, lo: float, hi: float
           ) -> tuple[NDArray, NDArray]:
    """Box ``center``/``half`` swept along hand ``axis`` by offsets ``lo``..``hi`` [m]."""
    c = center.copy()
    h = half.copy()
    c[axis] += (lo + hi) / 2.0
    h[axis] += (hi - lo) / 2.0
    return c, h


def hand_regions(
    width: float, stop_width: float, options: GraspOptions, geometry: PandaHandGeometry
) -> list[tuple[str, NDArray, NDArray]]:
    """Regions (name, centre, half extents in the hand frame [m]) a grasp must find free.

    The hand frame here is centred at the TCP. Palm and fingers open at
    ``width`` [m] swept back along -z by the approach distance; each finger's boxes
    swept along y from ``width`` to ``stop_width`` [m].
    """
    out = []
    for box, c, h in geometry.parts(width):
        c = c - np.array([0.0, 0.0, geometry.tcp])
        out.append((f"approach:{box.name}", *_swept(c, h, 2, -options.approach_distance, 0.0)))
        if box.side:
            shift = -box.side * (width - stop_width) / 2.0
            lo, hi = min(shift, 0.0), max(shift, 0.0)
            out.append((f"closing:{box.name}", *_swept(c, h, 1, lo, hi)))
    # cheap finger checks first, the big palm last
    out.sort(key=lambda r: float(np.prod(r[2])))
    return out
