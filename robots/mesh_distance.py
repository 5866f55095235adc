"""Exact signed distance to a closed triangle mesh (numba), with a numpy twin.

The distance is the Euclidean distance to the nearest triangle (closest point on
a triangle after Ericson, *Real-Time Collision Detection*, 5.1.5); the sign is
negative inside, decided by the generalized winding number (robust for closed,
consistently oriented meshes).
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


def mesh_signed_distance(
    points: NDArray[np.float64], vertices: NDArray[np.float64], faces: NDArray[np.int64]
) -> NDArray[np.float64]:
    """Signed distance [m] of ``points`` (n, 3) to a closed mesh; negative inside."""
    pts = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 3)
    tri = np.ascontiguousarray(np.asarray(vertices, np.float64)[np.asarray(faces, np.int64)])
    return mesh_signed_distance_nb(pts, tri)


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
