"""Compiled (numba) hot loops of the validity checks; numpy references live beside their callers.

``min_capsule_gap`` is :meth:`planners.geometry.ArmGeometry.capsule_gaps` followed by a
minimum over pairs; ``tests/planners/test_geometry.py`` checks that they agree.
"""

from __future__ import annotations

import numba as nb
import numpy as np


@nb.njit(cache=True, inline="always")
def _clamp01(x):  # pragma: no cover - compiled
    return min(max(x, 0.0), 1.0)


@nb.njit(cache=True)
def _seg_dist(w, i, k):  # pragma: no cover - compiled
    """Distance between segments w[i, 0:3]-w[i, 3:6] and w[k, 0:3]-w[k, 3:6] (Ericson 5.1.9)."""
    d1x, d1y, d1z = w[i, 3] - w[i, 0], w[i, 4] - w[i, 1], w[i, 5] - w[i, 2]
    d2x, d2y, d2z = w[k, 3] - w[k, 0], w[k, 4] - w[k, 1], w[k, 5] - w[k, 2]
    rx, ry, rz = w[i, 0] - w[k, 0], w[i, 1] - w[k, 1], w[i, 2] - w[k, 2]
    a = d1x * d1x + d1y * d1y + d1z * d1z
    e = d2x * d2x + d2y * d2y + d2z * d2z
    f = d2x * rx + d2y * ry + d2z * rz
    eps = 1e-12
    if a <= eps and e <= eps:
        s = 0.0
        t = 0.0
    elif a <= eps:
        s = 0.0
        t = _clamp01(f / e)
    else:
        c = d1x * rx + d1y * ry + d1z * rz
        if e <= eps:
            t = 0.0
            s = _clamp01(-c / a)
        else:
            b = d1x * d2x + d1y * d2y + d1z * d2z
            denom = a * e - b * b
            s = _clamp01((b * f - c * e) / denom) if denom > eps else 0.0
            t = (b * s + f) / e
            if t < 0.0:
                t = 0.0
                s = _clamp01(-c / a)
            elif t > 1.0:
                t = 1.0
                s = _clamp01((b - c) / a)
    x = rx + d1x * s - d2x * t
    y = ry + d1y * s - d2y * t
    z = rz + d1z * s - d2z * t
    return np.sqrt(x * x + y * y + z * z)


@nb.njit(cache=True)
def min_capsule_gap(frames, joint, a, b, radius, pi, pk):  # pragma: no cover - compiled
    """Smallest surface gap [m] per state over capsule pairs (pi[m], pk[m])."""
    n = frames.shape[0]
    m = joint.shape[0]
    out = np.empty(n)
    w = np.empty((m, 6))
    for s in range(n):
        for c in range(m):
            j = joint[c]
            for r in range(3):
                F0 = frames[s, j, r, 0]
                F1 = frames[s, j, r, 1]
                F2 = frames[s, j, r, 2]
                F3 = frames[s, j, r, 3]
                w[c, r] = F0 * a[c, 0] + F1 * a[c, 1] + F2 * a[c, 2] + F3
                w[c, 3 + r] = F0 * b[c, 0] + F1 * b[c, 1] + F2 * b[c, 2] + F3
        best = np.inf
        for q in range(pi.shape[0]):
            i = pi[q]
            k = pk[q]
            g = _seg_dist(w, i, k) - radius[i] - radius[k]
            if g < best:
                best = g
        out[s] = best
    return out
