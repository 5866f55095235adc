"""Compiled (numba) node operations of the sparse voxel tree behind :class:`explorer.map.VoxelMap`.

The tree has three fixed levels, like OpenVDB's: a dense ``top`` table whose
cells cover 64^3 voxels, ``mids`` nodes of 8^3 children that each cover 8^3
voxels, and ``leaves`` of 8^3 voxel states. A node entry ``v >= 0`` is the index
of a child; ``v < 0`` means the whole region has the uniform state ``-1 - v``.
Pools grow in Python (:class:`VoxelMap` checks capacity); kernels report
``OVERFLOW`` instead of writing past a pool, and every write kernel is
idempotent, so the caller grows the pools and runs it again. The sweeps that
write whole links into the tree are :mod:`explorer.map.kernels`'.
"""

from __future__ import annotations

import numba as nb
import numpy as np

UNEXPLORED = 0
EMPTY = 1
POSSIBLE_CONTACT = 2
CONTACT = 3

#: Kernel return status when a node pool is full (grow and call again).
OVERFLOW = -1


@nb.njit(cache=True, inline="always")
def code(state):
    """Node entry that stands for a uniform ``state``."""
    return -1 - state


@nb.njit(cache=True)
def _alloc(free, meta, hwm_slot, free_slot, capacity):
    if meta[free_slot] > 0:
        meta[free_slot] -= 1
        return free[meta[free_slot]]
    if meta[hwm_slot] >= capacity:
        return OVERFLOW
    idx = meta[hwm_slot]
    meta[hwm_slot] += 1
    return idx


@nb.njit(cache=True)
def leaf_lookup(top, mids, bi, bj, bk):
    """(leaf index, -1) of leaf block (bi, bj, bk), or (-1, uniform state)."""
    t = top[bi >> 3, bj >> 3, bk >> 3]
    if t < 0:
        return -1, -1 - t
    c = mids[t, bi & 7, bj & 7, bk & 7]
    if c < 0:
        return -1, -1 - c
    return c, -1


@nb.njit(cache=True)
def _ensure_mid(top, mids, mid_free, meta, ti, tj, tk):
    """Mid node index of top cell (ti, tj, tk), splitting a uniform cell; OVERFLOW if full."""
    t = top[ti, tj, tk]
    if t >= 0:
        return t
    m = _alloc(mid_free, meta, 0, 2, mids.shape[0])
    if m == OVERFLOW:
        return OVERFLOW
    mids[m, :, :, :] = t
    top[ti, tj, tk] = m
    return m


@nb.njit(cache=True)
def ensure_leaf(top, mids, leaves, mid_free, leaf_free, meta, bi, bj, bk):
    """Leaf index for block (bi, bj, bk), splitting uniform nodes; OVERFLOW if full."""
    t = _ensure_mid(top, mids, mid_free, meta, bi >> 3, bj >> 3, bk >> 3)
    if t == OVERFLOW:
        return OVERFLOW
    c = mids[t, bi & 7, bj & 7, bk & 7]
    if c >= 0:
        return c
    leaf = _alloc(leaf_free, meta, 1, 3, leaves.shape[0])
    if leaf == OVERFLOW:
        return OVERFLOW
    leaves[leaf, :, :, :] = -1 - c
    mids[t, bi & 7, bj & 7, bk & 7] = leaf
    return leaf


@nb.njit(cache=True)
def set_block_uniform(top, mids, leaves, mid_free, leaf_free, meta, bi, bj, bk, state):
    """Make block (bi, bj, bk) uniformly ``state``, freeing its leaf; False on overflow."""
    ti, tj, tk = bi >> 3, bj >> 3, bk >> 3
    if top[ti, tj, tk] == -1 - state:
        return True
    t = _ensure_mid(top, mids, mid_free, meta, ti, tj, tk)
    if t == OVERFLOW:
        return False
    c = mids[t, bi & 7, bj & 7, bk & 7]
    if c >= 0:
        leaf_free[meta[3]] = c
        meta[3] += 1
    mids[t, bi & 7, bj & 7, bk & 7] = -1 - state
    _collapse_mid(top, mids, mid_free, meta, ti, tj, tk)
    return True


@nb.njit(cache=True)
def _collapse_mid(top, mids, mid_free, meta, ti, tj, tk):
    t = top[ti, tj, tk]
    if t < 0:
        return
    first = mids[t, 0, 0, 0]
    if first >= 0:
        return
    for a in range(8):
        for b in range(8):
            for c in range(8):
                if mids[t, a, b, c] != first:
                    return
    top[ti, tj, tk] = first
    mid_free[meta[2]] = t
    meta[2] += 1


@nb.njit(cache=True)
def collapse_leaf_if_uniform(top, mids, leaves, mid_free, leaf_free, meta, bi, bj, bk, leaf):
    """Replace leaf ``leaf`` of block (bi, bj, bk) by a uniform entry if all its voxels agree."""
    first = leaves[leaf, 0, 0, 0]
    for a in range(8):
        for b in range(8):
            for c in range(8):
                if leaves[leaf, a, b, c] != first:
                    return
    set_block_uniform(top, mids, leaves, mid_free, leaf_free, meta, bi, bj, bk, first)


@nb.njit(cache=True)
def get_states(top, mids, leaves, ijk):
    """States of voxels ijk (n, 3) (all inside the grid)."""
    n = ijk.shape[0]
    out = np.empty(n, dtype=np.uint8)
    for r in range(n):
        i, j, k = ijk[r, 0], ijk[r, 1], ijk[r, 2]
        leaf, st = leaf_lookup(top, mids, i >> 3, j >> 3, k >> 3)
        if leaf >= 0:
            out[r] = leaves[leaf, i & 7, j & 7, k & 7]
        else:
            out[r] = st
    return out


@nb.njit(cache=True)
def set_states(top, mids, leaves, mid_free, leaf_free, meta, ijk, states):
    """Write states[r] into voxel ijk[r]; returns 0 or OVERFLOW (idempotent)."""
    for r in range(ijk.shape[0]):
        i, j, k = ijk[r, 0], ijk[r, 1], ijk[r, 2]
        leaf, st = leaf_lookup(top, mids, i >> 3, j >> 3, k >> 3)
        if leaf < 0:
            if st == states[r]:
                continue
            leaf = ensure_leaf(top, mids, leaves, mid_free, leaf_free, meta, i >> 3, j >> 3, k >> 3)
            if leaf == OVERFLOW:
                return OVERFLOW
        leaves[leaf, i & 7, j & 7, k & 7] = states[r]
    return 0


@nb.njit(cache=True)
def dense_box(top, mids, leaves, lo, hi):
    """Dense uint8 copy of voxels lo <= ijk < hi."""
    out = np.empty((hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]), dtype=np.uint8)
    for i in range(lo[0], hi[0]):
        for j in range(lo[1], hi[1]):
            for k in range(lo[2], hi[2]):
                leaf, st = leaf_lookup(top, mids, i >> 3, j >> 3, k >> 3)
                if leaf >= 0:
                    out[i - lo[0], j - lo[1], k - lo[2]] = leaves[leaf, i & 7, j & 7, k & 7]
                else:
                    out[i - lo[0], j - lo[1], k - lo[2]] = st
    return out


@nb.njit(cache=True)
def collapse_all(top, mids, leaves, mid_free, leaf_free, meta):
    """Merge every uniform leaf (and then mid) into its parent entry."""
    tx, ty, tz = top.shape
    for ti in range(tx):
        for tj in range(ty):
            for tk in range(tz):
                t = top[ti, tj, tk]
                if t < 0:
                    continue
                for a in range(8):
                    for b in range(8):
                        for c in range(8):
                            leaf = mids[t, a, b, c]
                            if leaf >= 0:
                                collapse_leaf_if_uniform(top, mids, leaves, mid_free, leaf_free,
                                                         meta, (ti << 3) + a, (tj << 3) + b,
                                                         (tk << 3) + c, leaf)
                                if top[ti, tj, tk] < 0:
                                    break
                        if top[ti, tj, tk] < 0:
                            break
                    if top[ti, tj, tk] < 0:
                        break


@nb.njit(cache=True)
def explored_bounds(top, mids, leaves):
    """Voxel index bounds (lo, hi exclusive) of all voxels that are not Unexplored."""
    lo = np.full(3, np.iinfo(np.int64).max, dtype=np.int64)
    hi = np.full(3, -1, dtype=np.int64)
    tx, ty, tz = top.shape
    for ti in range(tx):
        for tj in range(ty):
            for tk in range(tz):
                t = top[ti, tj, tk]
                if t == -1 - UNEXPLORED:
                    continue
                for a in range(8):
                    for b in range(8):
                        for c in range(8):
                            base_i = ((ti << 3) + a) << 3
                            base_j = ((tj << 3) + b) << 3
                            base_k = ((tk << 3) + c) << 3
                            e = t if t < 0 else mids[t, a, b, c]
                            if e == -1 - UNEXPLORED:
                                continue
                            if e < 0:
                                _grow(lo, hi, base_i, base_j, base_k)
                                _grow(lo, hi, base_i + 7, base_j + 7, base_k + 7)
                                continue
                            for x in range(8):
                                for y in range(8):
                                    for z in range(8):
                                        if leaves[e, x, y, z] != UNEXPLORED:
                                            _grow(lo, hi, base_i + x, base_j + y, base_k + z)
    return lo, hi + 1


@nb.njit(cache=True, inline="always")
def _grow(lo, hi, i, j, k):
    lo[0] = min(lo[0], i)
    lo[1] = min(lo[1], j)
    lo[2] = min(lo[2], k)
    hi[0] = max(hi[0], i)
    hi[1] = max(hi[1], j)
    hi[2] = max(hi[2], k)
