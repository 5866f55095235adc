"""Numba kernels that sweep a finger link into the sparse voxel tree (:mod:`explorer.map.tree`).

The predicates are written out scalar by scalar, in the same order of floating
point operations as the numpy reference in :mod:`explorer.map.kernels_ref`, so both
select bit-for-bit the same voxels. A voxel is *inside* a link when its whole
cube lies in the link shrunk by the margin:

- box (exact): ``|d_a| <= h_a - margin - res/2 * ||R[:, a]||_1`` on every box
  axis ``a``, ``d`` the voxel centre in the box frame;
- capsule, cylinder, sphere, mesh (conservative): the signed distance of the
  centre ``<= -(margin + res * sqrt(3) / 2)``; for a mesh the distance is read
  from a grid of samples and raised by the grid's half diagonal.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from explorer.map.tree import (
    EMPTY,
    OVERFLOW,
    POSSIBLE_CONTACT,
    collapse_leaf_if_uniform,
    ensure_leaf,
    leaf_lookup,
    set_block_uniform,
)

SHAPE_BOX = 0
SHAPE_CAPSULE = 1
SHAPE_CYLINDER = 2
SHAPE_SPHERE = 3
SHAPE_MESH = 4

_SQRT3_2 = 0.8660254037844386


@nb.njit(cache=True, inline="always")
def _empty(leaves, leaf, li, lj, lk):
    """Set a leaf voxel Empty: (1, 1 if it was in a contact set) if it changed, else (0, 0)."""
    v = leaves[leaf, li, lj, lk]
    if v == EMPTY:
        return 0, 0
    leaves[leaf, li, lj, lk] = EMPTY
    return 1, (1 if v >= POSSIBLE_CONTACT else 0)


@nb.njit(cache=True, inline="always")
def _voxel(block, local, origin, res):
    """Index and centre [m] along one axis of voxel ``local`` (0..7) of leaf block ``block``."""
    i = (block << 3) + local
    return i, origin + (i + 0.5) * res


@nb.njit(cache=True, inline="always")
def _box_pred(R, p, hs, cx, cy, cz):
    for a in range(3):
        d = R[0, a] * (cx - p[0]) + R[1, a] * (cy - p[1]) + R[2, a] * (cz - p[2])
        if abs(d) > hs[a]:
            return False
    return True


@nb.njit(cache=True)
def _index_range(center, extent, origin, res, n):
    lo = math.floor((center - extent - origin) / res - 0.5) - 1
    hi = math.ceil((center + extent - origin) / res - 0.5) + 1
    return max(lo, 0), min(hi, n - 1)


@nb.njit(cache=True, inline="always")
def _near_integer(x):
    f = x - math.floor(x)
    return f < 1e-6 or f > 1.0 - 1e-6


@nb.njit(cache=True)
def box_shrunk_half_extents(R, h, margin, res):
    """Half-extents the voxel centre must satisfy on each box axis (see module doc)."""
    hs = np.empty(3)
    for a in range(3):
        s = (abs(R[0, a]) + abs(R[1, a])) + abs(R[2, a])
        hs[a] = h[a] - margin - 0.5 * res * s
    return hs


@nb.njit(cache=True, inline="always")
def _column_interval(R, p, hs, w, cx, cy, nz, c0, zr):
    """Voxels k of column (cx, cy) whose centres pass the box predicate.

    Slab clipping in k units, branch-free in the common case. Returns
    ``(lo, hi, lo_f, hi_f, settle)``; (1, 0) is an empty column. When
    ``settle`` is True an end lies within 1e-6 voxel of an integer, or a level
    box axis (``w == 0``) is within 1e-9 m of binding, or a nearly level axis
    (``|R[2, a]| < 1e-3``, whose slab is huge in k units) may bind within the
    column, and the caller must settle the ends with :func:`_settle` (kept out
    of this function: calling it from here makes the common path five times
    slower in numba). ``zr`` [m] bounds ``|z - p_z|`` over the box: a nearly
    level axis that cannot bind within it is left out, and the column is cut to
    it (voxels beyond it are outside the box's bounds, so never inside).
    """
    klo_f = c0 - zr * abs(w[3])
    khi_f = c0 + zr * abs(w[3])
    level = False
    for a in range(3):
        A = R[0, a] * (cx - p[0]) + R[1, a] * (cy - p[1])
        if w[a] == 0.0:
            if abs(A) > hs[a] + 1e-9:
                return 1, 0, 0.0, 0.0, False
            level = level or abs(A) > hs[a] - 1e-9
            continue
        if abs(R[2, a]) < 1e-3:
            reach = abs(R[2, a]) * zr
            if abs(A) + reach < hs[a] - 1e-9:
                continue  # holds everywhere within zr of the centre
            if abs(A) - reach > hs[a] + 1e-9:
                return 1, 0, 0.0, 0.0, False
            level = True
        u = (hs[a] - A) * w[a] + c0
        v = (-hs[a] - A) * w[a] + c0
        klo_f = max(klo_f, min(u, v))
        khi_f = min(khi_f, max(u, v))
    if khi_f < -1.0 or klo_f > nz:
        return 1, 0, 0.0, 0.0, False
    klo = max(math.ceil(klo_f), 0)
    khi = min(math.floor(khi_f), nz - 1)
    if level or _near_integer(klo_f) or _near_integer(khi_f):
        return klo, khi, klo_f, khi_f, True
    if klo > khi:
        return 1, 0, 0.0, 0.0, False
    return klo, khi, klo_f, khi_f, False


@nb.njit(cache=True)
def _settle(R, p, hs, cx, cy, oz, res, nz, klo, khi, klo_f, khi_f):
    if klo > khi:
        kc = min(max(math.floor(0.5 * (klo_f + khi_f) + 0.5), 0), nz - 1)
        if khi_f - klo_f > -2.0 and _box_pred(R, p, hs, cx, cy, oz + (kc + 0.5) * res):
            klo = kc
            khi = kc
        else:
            return 1, 0
    while klo <= khi and not _box_pred(R, p, hs, cx, cy, oz + (klo + 0.5) * res):
        klo += 1
    while klo <= khi and not _box_pred(R, p, hs, cx, cy, oz + (khi + 0.5) * res):
        khi -= 1
    if klo > khi:
        return 1, 0
    while klo > 0 and _box_pred(R, p, hs, cx, cy, oz + (klo - 1 + 0.5) * res):
        klo -= 1
    while khi < nz - 1 and _box_pred(R, p, hs, cx, cy, oz + (khi + 1 + 0.5) * res):
        khi += 1
    return klo, khi


@nb.njit(cache=True)
def _any_column_meets(lo, hi, kb0, kb1):
    for li in range(8):
        for lj in range(8):
            if lo[li, lj] <= kb1 and hi[li, lj] >= kb0:
                return True
    return False


@nb.njit(cache=True, inline="always")
def full_block(all_cols, max_lo, min_hi, kb0, kb1):
    """True when every column of a block column covers voxels kb0..kb1."""
    return all_cols and max_lo <= kb0 and min_hi >= kb1


@nb.njit(cache=True)
def sweep_box(top, mids, leaves, mid_free, leaf_free, meta, shape, origin, res, R, p, h, margin):
    """Set Empty every voxel wholly inside the box of half-extents h shrunk by margin.

    Returns (status, voxels newly Empty, of which were PossibleContact/Contact).
    """
    nx, ny, nz = shape[0], shape[1], shape[2]
    hs = box_shrunk_half_extents(R, h, margin, res)
    if hs[0] < 0.0 or hs[1] < 0.0 or hs[2] < 0.0:
        return 0, 0, 0
    ext = np.empty(3)
    w = np.empty(4)  # k units per metre along each box axis; w[3]: along z
    for x in range(3):
        ext[x] = abs(R[x, 0]) * hs[0] + abs(R[x, 1]) * hs[1] + abs(R[x, 2]) * hs[2]
        w[x] = 1.0 / (R[2, x] * res) if abs(R[2, x]) >= 1e-12 else 0.0
    w[3] = 1.0 / res
    zr = ext[2] + res  # every centre inside the shrunk box is within ext[2] of p_z
    c0 = (p[2] - origin[2]) / res - 0.5
    i0, i1 = _index_range(p[0], ext[0], origin[0], res, nx)
    j0, j1 = _index_range(p[1], ext[1], origin[1], res, ny)
    k0, k1 = _index_range(p[2], ext[2], origin[2], res, nz)
    if i0 > i1 or j0 > j1 or k0 > k1:
        return 0, 0, 0
    lo = np.empty((8, 8), dtype=np.int64)
    hi = np.empty((8, 8), dtype=np.int64)
    changed = 0
    contact = 0
    for bi in range(i0 >> 3, (i1 >> 3) + 1):
        for bj in range(j0 >> 3, (j1 >> 3) + 1):
            # skip block columns that are already Empty over the whole k range
            work = False
            for bk in range(k0 >> 3, (k1 >> 3) + 1):
                leaf, st = leaf_lookup(top, mids, bi, bj, bk)
                if leaf >= 0 or st != EMPTY:
                    work = True
                    break
            if not work:
                continue
            kmin = nz
            kmax = -1
            max_lo = -1
            min_hi = nz
            all_cols = True
            for li in range(8):
                i, cx = _voxel(bi, li, origin[0], res)
                for lj in range(8):
                    j = (bj << 3) + lj
                    if i < i0 or i > i1 or j < j0 or j > j1:
                        lo[li, lj] = 1
                        hi[li, lj] = 0
                        all_cols = False
                        continue
                    cy = origin[1] + (j + 0.5) * res
                    a, b, af, bf, settle = _column_interval(R, p, hs, w, cx, cy, nz, c0, zr)
                    if settle:
                        a, b = _settle(R, p, hs, cx, cy, origin[2], res, nz, a, b, af, bf)
                    lo[li, lj] = a
                    hi[li, lj] = b
                    if a <= b:
                        kmin = min(kmin, a)
                        kmax = max(kmax, b)
                        max_lo = max(max_lo, a)
                        min_hi = min(min_hi, b)
                    else:
                        all_cols = False
            if kmin > kmax:
                continue
            for bk in range(kmin >> 3, (kmax >> 3) + 1):
                leaf, st = leaf_lookup(top, mids, bi, bj, bk)
                if leaf < 0 and st == EMPTY:
                    continue
                kb0 = bk << 3
                kb1 = kb0 + 7
                if full_block(all_cols, max_lo, min_hi, kb0, kb1):
                    if leaf >= 0:
                        for a in range(8):
                            for b in range(8):
                                for c in range(8):
                                    v = leaves[leaf, a, b, c]
                                    if v != EMPTY:
                                        changed += 1
                                        if v >= POSSIBLE_CONTACT:
                                            contact += 1
                    else:
                        changed += 512
                        if st >= POSSIBLE_CONTACT:
                            contact += 512
                    if not set_block_uniform(
                        top, mids, leaves, mid_free, leaf_free, meta, bi, bj, bk, EMPTY
                    ):
                        return OVERFLOW, changed, contact
                    continue
                if leaf < 0:
                    if not _any_column_meets(lo, hi, kb0, kb1):
                        continue
                    leaf = ensure_leaf(top, mids, leaves, mid_free, leaf_free, meta, bi, bj, bk)
                    if leaf == OVERFLOW:
                        return OVERFLOW, changed, contact
                for li in range(8):
                    for lj in range(8):
                        a = max(lo[li, lj], kb0)
                        b = min(hi[li, lj], kb1)
                        for k in range(a, b + 1):
                            dc, dk = _empty(leaves, leaf, li, lj, k & 7)
                            changed += dc
                            contact += dk
                collapse_leaf_if_uniform(
                    top, mids, leaves, mid_free, leaf_free, meta, bi, bj, bk, leaf
                )
    return 0, changed, contact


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
def sweep_sdf(top, mids, leaves, mid_free, leaf_free, meta, shape, origin, res, R, p, kind,
              params, grid, grid_origin, grid_spacing, bbox_center, bbox_half, threshold):
    """Set Empty every voxel whose centre has signed distance <= threshold (< 0).

    ``bbox_center``/``bbox_half`` bound the solid in its frame; the threshold is
    ``-(margin + res * sqrt(3) / 2)``. Returns like :func:`sweep_box`.
    """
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
