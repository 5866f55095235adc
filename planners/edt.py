"""Exact Euclidean distance transform of a voxel mask (numba), with a numpy reference.

``distance_to_mask(mask, cell)`` gives, for every cell, the distance [m] from its
centre to the centre of the nearest cell where ``mask`` is True (``inf`` when the
mask is empty). The kernel is the separable lower-envelope-of-parabolas method of
Felzenszwalb & Huttenlocher (2012), run along x, then y, then z; it is exact.
"""

from __future__ import annotations

from typing import Any

import numba as nb
import numpy as np
from numpy.typing import NDArray

#: Squared distance [cells^2] standing for "no masked cell": above any real one.
_BIG = 1e12


@nb.njit(cache=True)
def _edt_1d(f, d, v, z):  # pragma: no cover - compiled
    n = f.shape[0]
    k = 0
    v[0] = 0
    z[0] = -np.inf
    z[1] = np.inf
    for q in range(1, n):
        s = ((f[q] + q * q) - (f[v[k]] + v[k] * v[k])) / (2.0 * q - 2.0 * v[k])
        while s <= z[k]:
            k -= 1
            s = ((f[q] + q * q) - (f[v[k]] + v[k] * v[k])) / (2.0 * q - 2.0 * v[k])
        k += 1
        v[k] = q
        z[k] = s
        z[k + 1] = np.inf
    k = 0
    for q in range(n):
        while z[k + 1] < q:
            k += 1
        d[q] = (q - v[k]) * (q - v[k]) + f[v[k]]


@nb.njit(cache=True)
def _pass_along_first_axis(g, f, d, v, z):  # pragma: no cover - compiled
    """One separable pass: the 1-D transform along axis 0 of every line of ``g`` (in place)."""
    n, ny, nz = g.shape
    for j in range(ny):
        for k in range(nz):
            for i in range(n):
                f[i] = g[i, j, k]
            _edt_1d(f[:n], d[:n], v, z)
            for i in range(n):
                g[i, j, k] = d[i]


@nb.njit(cache=True)
def _squared_edt(g):  # pragma: no cover - compiled
    m = max(g.shape[0], g.shape[1], g.shape[2])
    f = np.empty(m)
    d = np.empty(m)
    v = np.empty(m, dtype=np.int64)
    z = np.empty(m + 1)
    _pass_along_first_axis(g, f, d, v, z)  # along x,
    _pass_along_first_axis(g.transpose((1, 0, 2)), f, d, v, z)  # then y (a view of g),
    _pass_along_first_axis(g.transpose((2, 1, 0)), f, d, v, z)  # then z
    return g


_kernel: Any = _squared_edt  # numba dispatchers are untyped


def distance_to_mask(mask: NDArray[np.bool_], cell: float) -> NDArray[np.float64]:
    """Distance [m] from each cell centre to the nearest True cell's centre (inf if none).

    Args:
        mask: boolean grid (nx, ny, nz).
        cell: cell edge [m].
    """
    g = np.where(mask, 0.0, _BIG).astype(np.float64)
    if not mask.any():
        return np.full(mask.shape, np.inf)
    sq = _kernel(g)
    out = np.sqrt(sq) * cell
    out[sq >= _BIG * 0.5] = np.inf
    return out


def distance_to_mask_reference(mask: NDArray[np.bool_], cell: float) -> NDArray[np.float64]:
    """Brute-force :func:`distance_to_mask` (for tests on small grids)."""
    on = np.argwhere(mask)
    if len(on) == 0:
        return np.full(mask.shape, np.inf)
    every = np.argwhere(np.ones_like(mask, dtype=bool))
    d2 = ((every[:, None, :] - on[None, :, :]) ** 2).sum(axis=2).min(axis=1)
    return (np.sqrt(d2) * cell).reshape(mask.shape)
