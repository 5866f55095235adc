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
def _squared_edt(g):  # pragma: no cover - compiled
    nx, ny, nz = g.shape
    m = max(nx, ny, nz)
    f = np.empty(m)
    d = np.empty(m)
    v = np.empty(m, dtype=np.int64)
    z = np.empty(m + 1)
    for j in range(ny):
        for k in range(nz):
            for i in range(nx):
                f[i] = g[i, j, k]
            _edt_1d(f[:nx], d[:nx], v, z)
            for i in range(nx):
                g[i, j, k] = d[i]
    for i in range(nx):
        for k in range(nz):
            for j in range(ny):
                f[j] = g[i, j, k]
            _edt_1d(f[:ny], d[:ny], v, z)
            for j in range(ny):
                g[i, j, k] = d[j]
    for i in range(nx):
        for j in range(ny):
            for k in range(nz):
                f[k] = g[i, j, k]
            _edt_1d(f[:nz], d[:nz], v, z)
            for k in range(nz):
                g[i, j, k] = d[k]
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
