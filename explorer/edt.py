"""Exact Euclidean distance transform of a 3-D grid (numba), with a numpy reference.

Felzenszwalb & Huttenlocher's lower-envelope algorithm, applied along each axis
in turn, gives for every voxel the squared distance (in voxel units) from its
centre to the nearest centre of a "site" voxel.
"""

from __future__ import annotations

import numba as nb
import numpy as np
from numpy.typing import NDArray

_INF = 1e20


@nb.njit(cache=True)
def _dt1d(f, d, v, z):  # squared distance transform of one line, in place into d
    n = f.shape[0]
    k = 0
    v[0] = 0
    z[0] = -_INF
    z[1] = _INF
    for q in range(1, n):
        s = ((f[q] + q * q) - (f[v[k]] + v[k] * v[k])) / (2.0 * q - 2.0 * v[k])
        while s <= z[k]:
            k -= 1
            s = ((f[q] + q * q) - (f[v[k]] + v[k] * v[k])) / (2.0 * q - 2.0 * v[k])
        k += 1
        v[k] = q
        z[k] = s
        z[k + 1] = _INF
    k = 0
    for q in range(n):
        while z[k + 1] < q:
            k += 1
        d[q] = (q - v[k]) * (q - v[k]) + f[v[k]]


@nb.njit(cache=True)
def _edt_sq(sites):
    nx, ny, nz = sites.shape
    g = np.empty((nx, ny, nz))
    for i in range(nx):
        for j in range(ny):
            for k in range(nz):
                g[i, j, k] = 0.0 if sites[i, j, k] else _INF
    n = max(nx, ny, nz)
    f = np.empty(n)
    d = np.empty(n)
    v = np.empty(n, dtype=np.int64)
    z = np.empty(n + 1)
    for i in range(nx):
        for j in range(ny):
            for k in range(nz):
                f[k] = g[i, j, k]
            _dt1d(f[:nz], d[:nz], v, z)
            for k in range(nz):
                g[i, j, k] = d[k]
    for i in range(nx):
        for k in range(nz):
            for j in range(ny):
                f[j] = g[i, j, k]
            _dt1d(f[:ny], d[:ny], v, z)
            for j in range(ny):
                g[i, j, k] = d[j]
    for j in range(ny):
        for k in range(nz):
            for i in range(nx):
                f[i] = g[i, j, k]
            _dt1d(f[:nx], d[:nx], v, z)
            for i in range(nx):
                g[i, j, k] = d[i]
    return g


def distance_to_sites(sites: NDArray[np.bool_]) -> NDArray[np.float64]:
    """Distance (in voxel edges) from each voxel centre to the nearest site centre.

    Where there is no site at all the result is +inf.
    """
    s = np.ascontiguousarray(sites, dtype=np.bool_)
    if s.ndim != 3:
        raise ValueError(f"sites must be a 3-D array, got shape {s.shape}")
    if not s.any():
        return np.full(s.shape, np.inf)
    return np.sqrt(_edt_sq(s))


def distance_to_sites_reference(sites: NDArray[np.bool_]) -> NDArray[np.float64]:
    """Brute-force numpy twin of :func:`distance_to_sites` (small grids only)."""
    s = np.asarray(sites, dtype=bool)
    if not s.any():
        return np.full(s.shape, np.inf)
    pts = np.argwhere(s).astype(np.float64)
    cells = np.argwhere(np.ones_like(s)).astype(np.float64)
    d2 = ((cells[:, None, :] - pts[None, :, :]) ** 2).sum(axis=2).min(axis=1)
    return np.sqrt(d2).reshape(s.shape)
