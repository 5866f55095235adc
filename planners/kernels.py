"""Compiled (numba) hot loops of the validity checks; numpy references live beside their callers.

``min_capsule_gap`` is :meth:`planners.geometry.ArmGeometry.capsule_gaps` followed by a
minimum over pairs; ``tests/planners/test_geometry.py`` checks that they agree. The
oriented-box tests' numpy twins are :mod:`planners.clearance`'s.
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


@nb.njit(cache=True)
def _field_lb(x, y, z, origin, cell, D):  # pragma: no cover - compiled
    """:meth:`planners.validity.DistanceField.lower_bound` for one point."""
    nx, ny, nz = D.shape
    px = min(max(x, origin[0]), origin[0] + nx * cell)
    py = min(max(y, origin[1]), origin[1] + ny * cell)
    pz = min(max(z, origin[2]), origin[2] + nz * cell)
    i = min(max(int(np.floor((px - origin[0]) / cell)), 0), nx - 1)
    j = min(max(int(np.floor((py - origin[1]) / cell)), 0), ny - 1)
    k = min(max(int(np.floor((pz - origin[2]) / cell)), 0), nz - 1)
    d = D[i, j, k]
    if np.isinf(d):
        return np.inf
    vx = px - (origin[0] + (i + 0.5) * cell)
    vy = py - (origin[1] + (j + 0.5) * cell)
    vz = pz - (origin[2] + (k + 0.5) * cell)
    inner = max(0.0, d - np.sqrt(vx * vx + vy * vy + vz * vz) - 0.5 * np.sqrt(3.0) * cell)
    ox, oy, oz = x - px, y - py, z - pz
    return np.sqrt(ox * ox + oy * oy + oz * oz + inner * inner)


@nb.njit(cache=True)
def spheres_clear(frames, joint, center, need, table_check, table_z, origin, cell, D,
                  ok):  # pragma: no cover - compiled
    """Clear ``ok[s]`` when a sphere of state s is within ``need`` of a blocked cell.

    Also where ``table_check`` and the sphere dips below ``table_z``
    (see :mod:`planners.validity`).
    """
    n = frames.shape[0]
    m = joint.shape[0]
    for s in range(n):
        if not ok[s]:
            continue
        for c in range(m):
            F = frames[s, joint[c]]
            x = F[0, 0] * center[c, 0] + F[0, 1] * center[c, 1] + F[0, 2] * center[c, 2] + F[0, 3]
            y = F[1, 0] * center[c, 0] + F[1, 1] * center[c, 1] + F[1, 2] * center[c, 2] + F[1, 3]
            z = F[2, 0] * center[c, 0] + F[2, 1] * center[c, 1] + F[2, 2] * center[c, 2] + F[2, 3]
            if table_check[c] and z - need[c] < table_z:
                ok[s] = False
                break
            if _field_lb(x, y, z, origin, cell, D) <= need[c]:
                ok[s] = False
                break


@nb.njit(cache=True)
def obb_overlaps_aabb(c, R, h, cb, hb):  # pragma: no cover - compiled
    """Whether an oriented box meets an axis-aligned one: the separating-axis test.

    The oriented box has centre ``c``, axes the columns of ``R``, half sizes ``h``;
    the axis-aligned box centre ``cb`` and half sizes ``hb``.
    """
    t0, t1, t2 = c[0] - cb[0], c[1] - cb[1], c[2] - cb[2]
    t = (t0, t1, t2)
    A = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            A[i, j] = abs(R[i, j]) + 1e-12
    for i in range(3):  # world axes
        if abs(t[i]) > hb[i] + A[i, 0] * h[0] + A[i, 1] * h[1] + A[i, 2] * h[2]:
            return False
    for j in range(3):  # the box's axes
        tr = t0 * R[0, j] + t1 * R[1, j] + t2 * R[2, j]
        if abs(tr) > hb[0] * A[0, j] + hb[1] * A[1, j] + hb[2] * A[2, j] + h[j]:
            return False
    for i in range(3):  # cross products of world axis i and box axis j
        for j in range(3):
            i1, i2 = (i + 1) % 3, (i + 2) % 3
            j1, j2 = (j + 1) % 3, (j + 2) % 3
            ra = hb[i1] * A[i2, j] + hb[i2] * A[i1, j]
            rb = h[j1] * A[i, j2] + h[j2] * A[i, j1]
            if abs(t[i2] * R[i1, j] - t[i1] * R[i2, j]) > ra + rb:
                return False
    return True


@nb.njit(cache=True)
def boxes_clear(poses, centres, halves, table_mask, cb, hb, zmin):  # pragma: no cover
    """Every oriented body box above ``zmin`` (where masked) and clear of the box."""
    c = np.empty(3)
    R = np.empty((3, 3))
    for b in range(poses.shape[0]):
        for i in range(3):
            for j in range(3):
                R[i, j] = poses[b, i, j]
            c[i] = (poses[b, i, 0] * centres[b, 0] + poses[b, i, 1] * centres[b, 1]
                    + poses[b, i, 2] * centres[b, 2] + poses[b, i, 3])
        if table_mask[b]:
            down = (abs(R[2, 0]) * halves[b, 0] + abs(R[2, 1]) * halves[b, 1]
                    + abs(R[2, 2]) * halves[b, 2])
            if c[2] - down < zmin:
                return False
        if obb_overlaps_aabb(c, R, halves[b], cb, hb):
            return False
    return True


@nb.njit(cache=True)
def joint_frames(q, placements):  # pragma: no cover - compiled
    """World frames (n, 8, 4, 4): base, then joint i = frame(i-1) @ placement(i) @ Rz(q_i)."""
    n, dof = q.shape
    out = np.zeros((n, dof + 1, 4, 4))
    for s in range(n):
        for r in range(4):
            out[s, 0, r, r] = 1.0
        for i in range(dof):
            A = out[s, i]
            P = placements[i]
            c = np.cos(q[s, i])
            sn = np.sin(q[s, i])
            B = out[s, i + 1]
            for r in range(4):
                m0 = A[r, 0] * P[0, 0] + A[r, 1] * P[1, 0] + A[r, 2] * P[2, 0] + A[r, 3] * P[3, 0]
                m1 = A[r, 0] * P[0, 1] + A[r, 1] * P[1, 1] + A[r, 2] * P[2, 1] + A[r, 3] * P[3, 1]
                m2 = A[r, 0] * P[0, 2] + A[r, 1] * P[1, 2] + A[r, 2] * P[2, 2] + A[r, 3] * P[3, 2]
                m3 = A[r, 0] * P[0, 3] + A[r, 1] * P[1, 3] + A[r, 2] * P[2, 3] + A[r, 3] * P[3, 3]
                B[r, 0] = m0 * c + m1 * sn
                B[r, 1] = m1 * c - m0 * sn
                B[r, 2] = m2
                B[r, 3] = m3
    return out
