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


@nb.njit(cache=True, inline="always")
def _steep_axis(r0, r1, h, w, dx, dy, c0):
    """The slab of one steep box axis in k units: ``(u, v)``, as :func:`_column_interval`."""
    A = r0 * dx + r1 * dy
    return (h - A) * w + c0, (-h - A) * w + c0


@nb.njit(cache=True, inline="always")
def _steep_interval(u0, v0, u1, v1, u2, v2, zlo, zhi, nz):
    """:func:`_column_interval`'s ends from the three slabs when every axis is steep.

    ``zlo``/``zhi`` are the column's cut to ``zr`` (``c0 -/+ zr |w[3]|``). The same
    floating point operations as :func:`_column_interval`, written out axis by
    axis (its loop over the axes runs three times slower in numba), so it returns
    the same values.
    """
    klo_f = max(max(max(zlo, min(u0, v0)), min(u1, v1)), min(u2, v2))
    khi_f = min(min(min(zhi, max(u0, v0)), max(u1, v1)), max(u2, v2))
    if khi_f < -1.0 or klo_f > nz:
        return 1, 0, 0.0, 0.0, False
    klo = max(math.ceil(klo_f), 0)
    khi = min(math.floor(khi_f), nz - 1)
    if _near_integer(klo_f) or _near_integer(khi_f):
        return klo, khi, klo_f, khi_f, True
    if klo > khi:
        return 1, 0, 0.0, 0.0, False
    return klo, khi, klo_f, khi_f, False


@nb.njit(cache=True)
def _block_column_reach(bi, bj, R, p, hs, w, origin, res, nz, c0, zr, steep):
    """Voxels k that any column of block column (bi, bj) may empty: ``(kmin, kmax)``.

    A cull, not the answer: every box axis's slab is widened by how far its
    coordinate can move over the block's 8 x 8 column centres (3.5 voxels from the
    block centre along x and y) and clipped at the block centre, so the interval
    holds every column's; 1e-3 voxel more on each end covers rounding (the
    predicates themselves are exact to about 1e-12 voxel). ``(1, 0)``: no column
    of the block meets the box. When some axis is not steep: ``(0, nz - 1)``.
    """
    if not steep:
        return 0, nz - 1
    cx = origin[0] + ((bi << 3) + 4) * res
    cy = origin[1] + ((bj << 3) + 4) * res
    klo_f = c0 - zr * abs(w[3])
    khi_f = c0 + zr * abs(w[3])
    for a in range(3):
        A = R[0, a] * (cx - p[0]) + R[1, a] * (cy - p[1])
        reach = hs[a] + 3.5 * res * (abs(R[0, a]) + abs(R[1, a]))
        u = (reach - A) * w[a] + c0
        v = (-reach - A) * w[a] + c0
        klo_f = max(klo_f, min(u, v))
        khi_f = min(khi_f, max(u, v))
    return max(math.ceil(klo_f - 1e-3), 0), min(math.floor(khi_f + 1e-3), nz - 1)


@nb.njit(cache=True)
def _block_columns(lo, hi, bi, bj, i0, i1, j0, j1, R, p, hs, w, origin, res, nz, c0, zr, steep):
    """Fill ``lo``/``hi`` (8, 8) with the k interval of each column of block column (bi, bj).

    Returns ``(kmin, kmax, max_lo, min_hi, all_cols)`` over the non-empty columns;
    ``all_cols`` is False when a column is empty or outside ``i0..i1 x j0..j1``.
    ``steep``: every box axis is steep, so :func:`_steep_interval` applies.
    """
    kmin = nz
    kmax = -1
    max_lo = -1
    min_hi = nz
    all_cols = True
    r00, r01, r02 = R[0, 0], R[0, 1], R[0, 2]
    r10, r11, r12 = R[1, 0], R[1, 1], R[1, 2]
    h0, h1, h2 = hs[0], hs[1], hs[2]
    w0, w1, w2 = w[0], w[1], w[2]
    zlo = c0 - zr * abs(w[3])
    zhi = c0 + zr * abs(w[3])
    for li in range(8):
        i, cx = _voxel(bi, li, origin[0], res)
        dx = cx - p[0]
        for lj in range(8):
            j = (bj << 3) + lj
            if i < i0 or i > i1 or j < j0 or j > j1:
                lo[li, lj] = 1
                hi[li, lj] = 0
                all_cols = False
                continue
            cy = origin[1] + (j + 0.5) * res
            if steep:
                dy = cy - p[1]
                u0, v0 = _steep_axis(r00, r10, h0, w0, dx, dy, c0)
                u1, v1 = _steep_axis(r01, r11, h1, w1, dx, dy, c0)
                u2, v2 = _steep_axis(r02, r12, h2, w2, dx, dy, c0)
                a, b, af, bf, settle = _steep_interval(u0, v0, u1, v1, u2, v2, zlo, zhi, nz)
            else:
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
    return kmin, kmax, max_lo, min_hi, all_cols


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
def sweep_box(top, mids, leaves, mid_free, leaf_free, meta, shape, origin, res, T, h, margin):
    """Set Empty every voxel wholly inside the box of half-extents h shrunk by margin.

    ``T`` is the box's 4x4 pose (passed whole: two slices cost more in Python than
    the kernel's time for a far link). Returns (status, voxels newly Empty, of
    which were PossibleContact/Contact).
    """
    R = T[:3, :3]
    p = T[:3, 3]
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
    steep = abs(R[2, 0]) >= 1e-3 and abs(R[2, 1]) >= 1e-3 and abs(R[2, 2]) >= 1e-3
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
            kr0, kr1 = _block_column_reach(bi, bj, R, p, hs, w, origin, res, nz, c0, zr, steep)
            kr0 = max(kr0, k0)
            kr1 = min(kr1, k1)
            if kr0 > kr1:
                continue
            # skip block columns that are already Empty over the k range they may reach
            work = False
            for bk in range(kr0 >> 3, (kr1 >> 3) + 1):
                leaf, st = leaf_lookup(top, mids, bi, bj, bk)
                if leaf >= 0 or st != EMPTY:
                    work = True
                    break
            if not work:
                continue
            kmin, kmax, max_lo, min_hi, all_cols = _block_columns(
                lo, hi, bi, bj, i0, i1, j0, j1, R, p, hs, w, origin, res, nz, c0, zr, steep
            )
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
