"""Exact signed distance to a closed triangle mesh (numba), with a numpy twin.

The distance is the Euclidean distance to the nearest triangle (closest point on
a triangle after Ericson, *Real-Time Collision Detection*, 5.1.5); the sign is
negative inside, decided by the generalized winding number (robust for closed,
consistently oriented meshes).

:func:`mesh_signed_distance` bins the triangles on a uniform grid: the nearest
triangle is searched cell shell by cell shell around each point until no farther
shell can hold a nearer one, and the sign is the parity of the crossings of a ray
up the point's column (triangles binned by columns). Its result is the brute-force
:func:`mesh_signed_distance_nb` 's (a test holds all three equal); it makes a
metric over a million voxel centres of a 5,000-triangle mesh take seconds, not minutes.
"""

from __future__ import annotations

import numba as nb
import numpy as np
from numpy.typing import NDArray


@nb.njit(cache=True, inline="always")
def _dot(ax, ay, az, bx, by, bz):
    return ax * bx + ay * by + az * bz


@nb.njit(cache=True)
def _closest_sq_dist(p, tri):
    """Squared distance from p to the triangle tri (3, 3) (Ericson 5.1.5), scalar code."""
    ax, ay, az = tri[0, 0], tri[0, 1], tri[0, 2]
    abx, aby, abz = tri[1, 0] - ax, tri[1, 1] - ay, tri[1, 2] - az
    acx, acy, acz = tri[2, 0] - ax, tri[2, 1] - ay, tri[2, 2] - az
    apx, apy, apz = p[0] - ax, p[1] - ay, p[2] - az
    d1 = _dot(abx, aby, abz, apx, apy, apz)
    d2 = _dot(acx, acy, acz, apx, apy, apz)
    if d1 <= 0.0 and d2 <= 0.0:
        u, v = 0.0, 0.0
    else:
        bpx, bpy, bpz = apx - abx, apy - aby, apz - abz
        d3 = _dot(abx, aby, abz, bpx, bpy, bpz)
        d4 = _dot(acx, acy, acz, bpx, bpy, bpz)
        cpx, cpy, cpz = apx - acx, apy - acy, apz - acz
        d5 = _dot(abx, aby, abz, cpx, cpy, cpz)
        d6 = _dot(acx, acy, acz, cpx, cpy, cpz)
        vc = d1 * d4 - d3 * d2
        vb = d5 * d2 - d1 * d6
        va = d3 * d6 - d5 * d4
        if d3 >= 0.0 and d4 <= d3:
            u, v = 1.0, 0.0
        elif vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:
            u, v = d1 / (d1 - d3), 0.0
        elif d6 >= 0.0 and d5 <= d6:
            u, v = 0.0, 1.0
        elif vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:
            u, v = 0.0, d2 / (d2 - d6)
        elif va <= 0.0 and (d4 - d3) >= 0.0 and (d5 - d6) >= 0.0:
            w = (d4 - d3) / ((d4 - d3) + (d5 - d6))
            u, v = 1.0 - w, w
        else:
            denom = 1.0 / (va + vb + vc)
            u, v = vb * denom, vc * denom
    dx = apx - u * abx - v * acx
    dy = apy - u * aby - v * acy
    dz = apz - u * abz - v * acz
    return dx * dx + dy * dy + dz * dz


@nb.njit(cache=True)
def _solid_angle(p, tri):
    """Signed solid angle of triangle tri seen from p (van Oosterom & Strackee)."""
    x0, x1, x2 = tri[0, 0] - p[0], tri[0, 1] - p[1], tri[0, 2] - p[2]
    y0, y1, y2 = tri[1, 0] - p[0], tri[1, 1] - p[1], tri[1, 2] - p[2]
    z0, z1, z2 = tri[2, 0] - p[0], tri[2, 1] - p[1], tri[2, 2] - p[2]
    lx = np.sqrt(x0 * x0 + x1 * x1 + x2 * x2)
    ly = np.sqrt(y0 * y0 + y1 * y1 + y2 * y2)
    lz = np.sqrt(z0 * z0 + z1 * z1 + z2 * z2)
    det = x0 * (y1 * z2 - y2 * z1) - x1 * (y0 * z2 - y2 * z0) + x2 * (y0 * z1 - y1 * z0)
    den = (
        lx * ly * lz
        + _dot(x0, x1, x2, y0, y1, y2) * lz
        + _dot(y0, y1, y2, z0, z1, z2) * lx
        + _dot(z0, z1, z2, x0, x1, x2) * ly
    )
    return 2.0 * np.arctan2(det, den)


@nb.njit(cache=True)
def mesh_signed_distance_nb(points, triangles):
    """Signed distance of each point to the mesh given as triangles (f, 3, 3)."""
    n = points.shape[0]
    out = np.empty(n)
    for i in range(n):
        p = points[i]
        best = np.inf
        wind = 0.0
        for f in range(triangles.shape[0]):
            dd = _closest_sq_dist(p, triangles[f])
            if dd < best:
                best = dd
            wind += _solid_angle(p, triangles[f])
        dist = np.sqrt(best)
        out[i] = -dist if wind > 2.0 * np.pi else dist
    return out


@nb.njit(cache=True)
def mesh_closest_face_nb(points, triangles):
    """Index of the triangle nearest each point."""
    n = points.shape[0]
    out = np.empty(n, dtype=np.int64)
    for i in range(n):
        best = np.inf
        arg = 0
        for f in range(triangles.shape[0]):
            dd = _closest_sq_dist(points[i], triangles[f])
            if dd < best:
                best = dd
                arg = f
        out[i] = arg
    return out


@nb.njit(cache=True)
def _bin(tri, lo, cell, n, columns):
    """CSR lists of the triangles whose bounds meet each cell (or xy column)."""
    nc = n[0] * n[1] if columns else n[0] * n[1] * n[2]
    count = np.zeros(nc + 1, dtype=np.int64)
    rng = np.empty((tri.shape[0], 6), dtype=np.int64)
    for f in range(tri.shape[0]):
        for a in range(3):
            t_lo = min(tri[f, 0, a], tri[f, 1, a], tri[f, 2, a])
            t_hi = max(tri[f, 0, a], tri[f, 1, a], tri[f, 2, a])
            rng[f, a] = min(max(int(np.floor((t_lo - lo[a]) / cell)), 0), n[a] - 1)
            rng[f, 3 + a] = min(max(int(np.floor((t_hi - lo[a]) / cell)), 0), n[a] - 1)
        for i in range(rng[f, 0], rng[f, 3] + 1):
            for j in range(rng[f, 1], rng[f, 4] + 1):
                if columns:
                    count[i * n[1] + j + 1] += 1
                else:
                    for k in range(rng[f, 2], rng[f, 5] + 1):
                        count[(i * n[1] + j) * n[2] + k + 1] += 1
    start = np.cumsum(count)
    items = np.empty(start[-1], dtype=np.int64)
    fill = start[:-1].copy()
    for f in range(tri.shape[0]):
        for i in range(rng[f, 0], rng[f, 3] + 1):
            for j in range(rng[f, 1], rng[f, 4] + 1):
                if columns:
                    c = i * n[1] + j
                    items[fill[c]] = f
                    fill[c] += 1
                else:
                    for k in range(rng[f, 2], rng[f, 5] + 1):
                        c = (i * n[1] + j) * n[2] + k
                        items[fill[c]] = f
                        fill[c] += 1
    return start, items


@nb.njit(cache=True)
def _crossings_above(px, py, pz, tri, start, items, c):
    """Triangles of column ``c`` that the ray up from (px, py, pz) crosses."""
    hits = 0
    for m in range(start[c], start[c + 1]):
        t = tri[items[m]]
        x0, y0 = t[0, 0] - px, t[0, 1] - py
        x1, y1 = t[1, 0] - px, t[1, 1] - py
        x2, y2 = t[2, 0] - px, t[2, 1] - py
        w0 = x1 * y2 - x2 * y1
        w1 = x2 * y0 - x0 * y2
        w2 = x0 * y1 - x1 * y0
        if not ((w0 > 0.0 and w1 > 0.0 and w2 > 0.0) or (w0 < 0.0 and w1 < 0.0 and w2 < 0.0)):
            continue
        z = (w0 * t[0, 2] + w1 * t[1, 2] + w2 * t[2, 2]) / (w0 + w1 + w2)
        if z > pz:
            hits += 1
    return hits


@nb.njit(cache=True)
def mesh_signed_distance_grid(points, tri, lo, cell, n, cap=np.inf):
    """:func:`mesh_signed_distance_nb` through a uniform grid of triangle bins.

    A distance beyond ``cap`` [m] is reported as ``cap`` (the sign stays exact): the
    search stops there.
    """
    s3, i3 = _bin(tri, lo, cell, n, False)
    s2, i2 = _bin(tri, lo, cell, n, True)
    out = np.empty(points.shape[0])
    # the ray starts a hair off the point so that it does not run along an edge
    ex, ey = 1.3e-9 * 0.7071067811865476, 1.3e-9 * 0.5773502691896258
    for q in range(points.shape[0]):
        p = points[q]
        c0 = np.empty(3, dtype=np.int64)
        for a in range(3):
            c0[a] = min(max(int(np.floor((p[a] - lo[a]) / cell)), 0), n[a] - 1)
        best = np.inf
        kmax = max(n[0], n[1], n[2])
        for k in range(kmax + 1):
            for i in range(c0[0] - k, c0[0] + k + 1):
                if i < 0 or i >= n[0]:
                    continue
                for j in range(c0[1] - k, c0[1] + k + 1):
                    if j < 0 or j >= n[1]:
                        continue
                    edge_ij = abs(i - c0[0]) == k or abs(j - c0[1]) == k
                    for kk in range(c0[2] - k, c0[2] + k + 1):
                        if kk < 0 or kk >= n[2]:
                            continue
                        if not edge_ij and abs(kk - c0[2]) != k:
                            continue  # inside the shell: visited already
                        c = (i * n[1] + j) * n[2] + kk
                        for m in range(s3[c], s3[c + 1]):
                            dd = _closest_sq_dist(p, tri[i3[m]])
                            if dd < best:
                                best = dd
            # every cell not yet visited is at least k cells away from the point's
            if best <= (k * cell) ** 2 or k * cell >= cap:
                break
        px, py = p[0] + ex, p[1] + ey
        ci = int(np.floor((px - lo[0]) / cell))
        cj = int(np.floor((py - lo[1]) / cell))
        inside = False
        if 0 <= ci < n[0] and 0 <= cj < n[1]:
            inside = _crossings_above(px, py, p[2], tri, s2, i2, ci * n[1] + cj) % 2 == 1
        dist = min(np.sqrt(best), cap)
        out[q] = -dist if inside else dist
    return out


#: Cells along the longest side of a mesh's bounds in :func:`mesh_signed_distance`'s grid.
GRID_CELLS = 32


def mesh_signed_distance(
    points: NDArray[np.float64], vertices: NDArray[np.float64], faces: NDArray[np.int64],
    cap: float | None = None,
) -> NDArray[np.float64]:
    """Signed distance [m] of ``points`` (n, 3) to a closed mesh; negative inside.

    With ``cap`` [m], a distance beyond it is reported as ``cap`` (sign exact), faster.
    """
    pts = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 3)
    tri = np.ascontiguousarray(np.asarray(vertices, np.float64)[np.asarray(faces, np.int64)])
    if len(pts) * len(tri) < 200_000:
        d = mesh_signed_distance_nb(pts, tri)
        return d if cap is None else np.clip(d, -cap, cap)
    v = tri.reshape(-1, 3)
    lo, hi = v.min(axis=0), v.max(axis=0)
    cell = max(float(np.max(hi - lo)) / GRID_CELLS, 1e-6)
    lo = lo - 1e-9
    n = np.maximum(np.ceil((hi - lo) / cell).astype(np.int64), 1)
    return mesh_signed_distance_grid(pts, tri, lo, cell, n, np.inf if cap is None else cap)


def mesh_signed_distance_reference(
    points: NDArray[np.float64], vertices: NDArray[np.float64], faces: NDArray[np.int64]
) -> NDArray[np.float64]:
    """Pure-numpy twin of :func:`mesh_signed_distance` (slow; for tests).

    Distance from trimesh's closest-point query, sign from the winding number.
    """
    import trimesh

    mesh = trimesh.Trimesh(vertices=vertices, faces=faces, process=False)
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    _, dist, _ = trimesh.proximity.closest_point_naive(mesh, pts)
    tri = vertices[faces]  # (f, 3, 3)
    x = tri[None, :, 0, :] - pts[:, None, :]
    y = tri[None, :, 1, :] - pts[:, None, :]
    z = tri[None, :, 2, :] - pts[:, None, :]
    lx, ly, lz = (np.linalg.norm(v, axis=2) for v in (x, y, z))
    det = np.einsum("pfi,pfi->pf", x, np.cross(y, z))
    den = (
        lx * ly * lz
        + np.einsum("pfi,pfi->pf", x, y) * lz
        + np.einsum("pfi,pfi->pf", y, z) * lx
        + np.einsum("pfi,pfi->pf", z, x) * ly
    )
    wind = (2.0 * np.arctan2(det, den)).sum(axis=1)
    return np.where(wind > 2.0 * np.pi, -dist, dist)
