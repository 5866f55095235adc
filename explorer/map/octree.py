"""Leaf count of the minimal region octree (the paper's node count).

A region octree over the map merges eight children into one leaf whenever all
eight are leaves of one state; the count of its leaves after all merges is what
the paper reports as "nodes" (~3000 per planar experiment, with a quadtree).
:func:`count_region_leaves` computes it from the sparse tree without expanding
uniform regions; :func:`count_region_leaves_dense` is the plain reference on a
dense array.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

_MIXED = -1


def _merge(states: NDArray[np.int64], counts: NDArray[np.int64], dims: int) -> tuple:
    """One merge level over the last ``dims`` axes (each of even length)."""
    lead = states.shape[: states.ndim - dims]
    tail = states.shape[states.ndim - dims :]
    shape = list(lead)
    for n in tail:
        shape += [n // 2, 2]
    s = states.reshape(shape)
    c = counts.reshape(shape)
    child_axes = tuple(len(lead) + 2 * d + 1 for d in range(dims))
    first = np.take(s, [0], axis=child_axes[0])
    for ax in child_axes[1:]:
        first = np.take(first, [0], axis=ax)
    uniform = np.all(s == first, axis=child_axes) & (first.squeeze(child_axes) != _MIXED)
    merged_states = np.where(uniform, first.squeeze(child_axes), _MIXED)
    merged_counts = np.where(uniform, 1, c.sum(axis=child_axes))
    return merged_states, merged_counts


def _reduce_to_root(states: NDArray, counts: NDArray, dims: int) -> tuple:
    while states.shape[-1] > 1:
        states, counts = _merge(states, counts, dims)
    return states, counts


def _pad_pow2(states: NDArray, counts: NDArray, fill: int) -> tuple:
    side = 1
    while side < max(states.shape):
        side *= 2
    pad = [(0, side - n) for n in states.shape]
    return (
        np.pad(states, pad, constant_values=fill),
        np.pad(counts, pad, constant_values=1),
    )


def count_region_leaves_dense(states: NDArray[np.uint8]) -> int:
    """Reference: leaves of the minimal region tree over a dense 2-D or 3-D array.

    The array is padded to a power-of-two square/cube with Unexplored (0).
    """
    s = states.astype(np.int64)
    c = np.ones_like(s)
    s, c = _pad_pow2(s, c, 0)
    _, c = _reduce_to_root(s, c, s.ndim)
    return int(c.reshape(-1)[0])


def count_region_leaves(top: NDArray, mids: NDArray, leaves: NDArray, n_mid: int,
                        n_leaf: int) -> int:
    """Leaves of the minimal region octree over a sparse tree's pools (see the module doc).

    Args:
        top: the tree's top table (:mod:`explorer.map.kernels`).
        mids: its inner nodes.
        leaves: its leaves.
        n_mid: how many of ``mids`` are in use.
        n_leaf: how many of ``leaves`` are in use.
    """
    # leaves: (L, 8, 8, 8) -> per-leaf (state, count)
    ls = leaves[:n_leaf].astype(np.int64)
    lc = np.ones_like(ls)
    ls, lc = _reduce_to_root(ls, lc, 3)
    ls, lc = ls.reshape(-1), lc.reshape(-1)
    # mids: children are leaf indices or uniform codes
    m = mids[:n_mid].astype(np.int64)
    is_leaf = m >= 0
    ms = np.where(is_leaf, ls[np.where(is_leaf, m, 0)] if n_leaf else _MIXED, -1 - m)
    mc = np.where(is_leaf, lc[np.where(is_leaf, m, 0)] if n_leaf else 1, 1)
    ms, mc = _reduce_to_root(ms, mc, 3)
    ms, mc = ms.reshape(-1), mc.reshape(-1)
    t = top.astype(np.int64)
    is_mid = t >= 0
    ts = np.where(is_mid, ms[np.where(is_mid, t, 0)] if n_mid else _MIXED, -1 - t)
    tc = np.where(is_mid, mc[np.where(is_mid, t, 0)] if n_mid else 1, 1)
    ts, tc = _pad_pow2(ts, tc, 0)
    _, tc = _reduce_to_root(ts, tc, 3)
    return int(tc.reshape(-1)[0])
