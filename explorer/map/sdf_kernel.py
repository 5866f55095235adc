"""Numba kernel that sweeps a curved link (capsule, cylinder, sphere, mesh) into the tree.

The conservative predicate of :mod:`explorer.map.kernels`: a voxel is inside when
the signed distance of its centre is ``<= -(margin + res * sqrt(3) / 2)``; a mesh's
distance is read from a grid of samples and raised by the grid's half diagonal.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from explorer.map.kernels import (
    SHAPE_CAPSULE,
    SHAPE_CYLINDER,
    SHAPE_SPHERE,
    _empty,
    _index_range,
    _voxel,
)
from explorer.map.tree import EMPTY, OVERFLOW, collapse_leaf_if_uniform, ensure_leaf, leaf_lookup

_SQRT3_2 = 0.8660254037844386


@nb.njit(cache=True)
def sdf_value(kind, params, grid, grid_origin, grid_spacing, d0, d1, d2):
    """Upper bound of the signed distance [m] at local point d (exact but for the mesh grid)."""
    if kind == SHAPE_CAPSULE:
        half = params[1]
        dz = d2 - min(max(d2, -half), half)
        return np.sqrt(d0 * d0 + d1 * d1 + dz * dz) - params[0]
    if kind == SHAPE_CYLINDER:
        dr = np.sqrt(d0 * d0 + d1 * d1) - params[0]
        dz = abs(d2) - params[1]
        er = max(dr, 0.0)
        ez = max(dz, 0.0)
        return np.sqrt(er * er + ez * ez) + min(max(dr, dz), 0.0)
    if kind == SHAPE_SPHERE:
        return np.sqrt(d0 * d0 + d1 * d1 + d2 * d2) - params[0]
    # mesh: nearest grid sample, raised by the largest distance to it
    gi = math.floor((d0 - grid_origin[0]) / grid_spacing + 0.5)
    gj = math.floor((d1 - grid_origin[1]) / grid_spacing + 0.5)
    gk = math.floor((d2 - grid_origin[2]) / grid_spacing + 0.5)
    if gi < 0 or gj < 0 or gk < 0:
        return np.inf
    if gi >= grid.shape[0] or gj >= grid.shape[1] or gk >= grid.shape[2]:
        return np.inf
    return grid[gi, gj, gk] + grid_spacing * _SQRT3_2


@nb.njit(cache=True)
def sweep_sdf(top, mids, leaves, mid_free, leaf_free, meta, shape, origin, res, T, kind,
              params, grid, grid_origin, grid_spacing, bbox_center, bbox_half, threshold):
    """Set Empty every voxel whose centre has signed distance <= threshold (< 0).

    ``T`` is the solid's 4x4 pose.
    ``bbox_center``/``bbox_half`` bound the solid in its frame; the threshold is
    ``-(margin + res * sqrt(3) / 2)``. Returns like :func:`sweep_box`.
    """
    R = T[:3, :3]
    p = T[:3, 3]
    nx, ny, nz = shape[0], shape[1], shape[2]
    # world position of the bounding box centre
    q = np.empty(3)
    for x in range(3):
        q[x] = p[x] + R[x, 0] * bbox_center[0] + R[x, 1] * bbox_center[1] + R[x, 2] * bbox_center[2]
    ext = np.empty(3)
    for x in range(3):
        ext[x] = (
            abs(R[x, 0]) * bbox_half[0] + abs(R[x, 1]) * bbox_half[1] + abs(R[x, 2]) * bbox_half[2]
        )
    i0, i1 = _index_range(q[0], ext[0], origin[0], res, nx)
    j0, j1 = _index_range(q[1], ext[1], origin[1], res, ny)
    k0, k1 = _index_range(q[2], ext[2], origin[2], res, nz)
    if i0 > i1 or j0 > j1 or k0 > k1:
        return 0, 0, 0
    mask = np.zeros((8, 8, 8), dtype=np.bool_)
    changed = 0
    contact = 0
    for bi in range(i0 >> 3, (i1 >> 3) + 1):
        for bj in range(j0 >> 3, (j1 >> 3) + 1):
            for bk in range(k0 >> 3, (k1 >> 3) + 1):
                leaf, st = leaf_lookup(top, mids, bi, bj, bk)
                if leaf < 0 and st == EMPTY:
                    continue
                anyv = False
                for li in range(8):
                    i, cx = _voxel(bi, li, origin[0], res)
                    for lj in range(8):
                        j, cy = _voxel(bj, lj, origin[1], res)
                        for lk in range(8):
                            k, cz = _voxel(bk, lk, origin[2], res)
                            mask[li, lj, lk] = False
                            if i < i0 or i > i1 or j < j0 or j > j1 or k < k0 or k > k1:
                                continue
                            d0 = (
                                R[0, 0] * (cx - p[0])
                                + R[1, 0] * (cy - p[1])
                                + R[2, 0] * (cz - p[2])
                            )
                            d1 = (
                                R[0, 1] * (cx - p[0])
                                + R[1, 1] * (cy - p[1])
                                + R[2, 1] * (cz - p[2])
                            )
                            d2 = (
                                R[0, 2] * (cx - p[0])
                                + R[1, 2] * (cy - p[1])
                                + R[2, 2] * (cz - p[2])
                            )
                            if abs(d0 - bbox_center[0]) > bbox_half[0]:
                                continue
                            if abs(d1 - bbox_center[1]) > bbox_half[1]:
                                continue
                            if abs(d2 - bbox_center[2]) > bbox_half[2]:
                                continue
                            if (
                                sdf_value(kind, params, grid, grid_origin, grid_spacing, d0, d1, d2)
                                <= threshold
                            ):
                                mask[li, lj, lk] = True
                                anyv = True
                if not anyv:
                    continue
                leaf = ensure_leaf(top, mids, leaves, mid_free, leaf_free, meta, bi, bj, bk)
                if leaf == OVERFLOW:
                    return OVERFLOW, changed, contact
                for li, lj, lk in np.ndindex(8, 8, 8):
                    if mask[li, lj, lk]:
                        dc, dk = _empty(leaves, leaf, li, lj, lk)
                        changed += dc
                        contact += dk
                collapse_leaf_if_uniform(
                    top, mids, leaves, mid_free, leaf_free, meta, bi, bj, bk, leaf
                )
    return 0, changed, contact
