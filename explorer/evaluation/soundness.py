"""Soundness cube by cube: Empty voxels whose cube holds a part of a true solid (ground truth).

A grasp planner trusts an Empty voxel's whole cube, so the count that matters is of Empty
voxels whose closed cube meets the solid *eroded* by ``tol`` (a part of the solid deeper than
``tol`` [m] lies in the cube; the tolerance absorbs round-off and pybullet's contact slop, not
the sweeper's margins). The test is exact for the primitives:

- sphere (any pose): the distance from its centre to the cube is below ``radius - tol``;
- box (any pose): the cube meets the box shrunk by ``tol`` (separating-axis test, the cube an
  axis-aligned box, vectorised over the cubes);
- cylinder whose axis is vertical (any yaw): the cube's z range meets the cylinder's shrunk by
  ``tol``, and the disc of radius ``radius - tol`` meets the cube's square;

and, for meshes (and a tilted cylinder), conservative sampling: a probe of a 9 x 9 x 9 grid in
the cube lies deeper than ``tol`` inside the solid, or a surface sample (at most a quarter voxel
apart) lies in the cube shrunk by ``tol``. The centre test, :func:`soundness_violations`, is
kept as ``soundness_violations_centre``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import trimesh
from numpy.typing import NDArray

from explorer.evaluation.solids import Solid
from explorer.map.voxel_map import State, VoxelMap
from robots.poses import transform_points
from robots.shapes import Box, Cylinder, Sphere

#: Depth [m] a part of the solid must reach into a cube to count (round-off, contact slop).
CUBE_TOLERANCE = 5e-5
_SQRT3_2 = 0.8660254037844386


def _box_distance(points: NDArray[np.float64], lo: NDArray[np.float64],
                  hi: NDArray[np.float64]) -> NDArray[np.float64]:
    """Distance [m] of points (n, d) to the boxes lo..hi (n, d) (0 inside)."""
    return np.linalg.norm(np.maximum(np.maximum(lo - points, points - hi), 0.0), axis=-1)


def _cubes_meet_box(centres: NDArray[np.float64], h: float, solid: Solid, half: NDArray
                    ) -> NDArray[np.bool_]:
    """Whether each cube (centre, half edge ``h``) meets the solid's box of half sizes ``half``.

    Separating axes: the world axes, the box's axes, and their nine cross products.
    """
    R, p = solid.pose[:3, :3], solid.pose[:3, 3]
    A = np.abs(R)
    t = p - centres  # (n, 3), the box's centre from each cube's
    hb = np.full(3, h)
    meet = np.all(np.abs(t) <= hb + A @ half, axis=1)  # world axes
    meet &= np.all(np.abs(t @ R) <= hb @ A + half, axis=1)  # the box's axes
    for i in range(3):
        for j in range(3):
            i1, i2, j1, j2 = (i + 1) % 3, (i + 2) % 3, (j + 1) % 3, (j + 2) % 3
            ra = hb[i1] * A[i2, j] + hb[i2] * A[i1, j]
            rb = half[j1] * A[i, j2] + half[j2] * A[i, j1]
            meet &= np.abs(t[:, i2] * R[i1, j] - t[:, i1] * R[i2, j]) <= ra + rb
    return meet


def cubes_meet_exactly(centres: NDArray[np.float64], h: float, solid: Solid,
                        tol: float) -> NDArray[np.bool_] | None:
    """The exact test for a primitive (None where there is none: meshes, tilted cylinders)."""
    shape, R, p = solid.shape, solid.pose[:3, :3], solid.pose[:3, 3]
    if isinstance(shape, Sphere):
        return _box_distance(p[None, :], centres - h, centres + h) < shape.radius - tol
    if isinstance(shape, Box):
        return _cubes_meet_box(centres, h, solid, shape.half_extents - tol)
    if isinstance(shape, Cylinder) and abs(abs(R[2, 2]) - 1.0) < 1e-12:
        half_z = 0.5 * shape.height - tol
        in_z = np.abs(centres[:, 2] - p[2]) < half_z + h
        in_xy = _box_distance(p[None, :2], centres[:, :2] - h, centres[:, :2] + h) < (
            shape.radius - tol)
        return in_z & in_xy
    return None


def _cubes_meet_sampled(centres: NDArray[np.float64], res: float, solid: Solid, tol: float,
                        vmap: VoxelMap, ijk: NDArray[np.int64]) -> NDArray[np.bool_]:
    """Probes in each cube deeper than ``tol``, or surface samples in the shrunk cube."""
    g = (np.arange(9) / 8.0 - 0.5) * res
    probes = np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3)
    meet = np.zeros(len(centres), dtype=bool)
    for s in range(0, len(centres), 256):  # 729 probes a cube: in chunks
        pts = (centres[s:s + 256, None, :] + probes[None]).reshape(-1, 3)
        depth = solid.signed_distance(pts, cap=2.0 * tol).reshape(-1, len(probes))
        meet[s:s + 256] = np.any(depth < -tol, axis=1)
    tm: trimesh.Trimesh = solid.shape.to_trimesh()
    count = int(np.ceil(float(tm.area) / (0.25 * res) ** 2))
    surface = transform_points(solid.pose, np.asarray(trimesh.sample.sample_surface(
        tm, count, seed=0)[0]))
    grid = vmap.grid
    cell = grid.index_of(surface)
    ok = grid.in_grid(cell)
    cell, surface = cell[ok], surface[ok]
    offset = np.abs(surface - grid.centers(cell))
    inner = np.all(offset <= 0.5 * res - tol, axis=1)  # inside the cube shrunk by tol
    hit = set(grid.linear(cell[inner]).tolist())
    if hit:
        meet |= np.isin(grid.linear(ijk), np.fromiter(hit, dtype=np.int64))
    return meet


def cube_soundness_violations(vmap: VoxelMap, solids: Sequence[Solid],
                              tol: float = CUBE_TOLERANCE) -> int:
    """Empty voxels whose cube holds a part of any solid deeper than ``tol`` [m] (see module)."""
    g = vmap.grid
    res = g.resolution
    h = 0.5 * res
    bad: set[int] = set()
    for s in solids:
        lo, hi = s.world_bounds()
        ilo = np.clip(g.index_of(lo)[0] - 1, 0, g.shape)
        ihi = np.clip(g.index_of(hi)[0] + 2, 0, g.shape)
        if np.any(ihi <= ilo):
            continue
        ijk = np.argwhere(vmap.dense(ilo, ihi) == State.EMPTY).astype(np.int64) + ilo
        if not len(ijk):
            continue
        c = g.centers(ijk)
        # a farther centre's cube is clear of it
        near = s.signed_distance(c, cap=res) < _SQRT3_2 * res
        ijk, c = ijk[near], c[near]
        if not len(ijk):
            continue
        meet = cubes_meet_exactly(c, h, s, tol)
        if meet is None:
            meet = _cubes_meet_sampled(c, res, s, tol, vmap, ijk)
        bad.update(g.linear(ijk[meet]).tolist())
    return len(bad)


def _voxels_near(vmap: VoxelMap, solid: Solid, state: int) -> NDArray[np.int64]:
    lo, hi = solid.world_bounds()
    g = vmap.grid
    ilo = np.clip(g.index_of(lo)[0] - 1, 0, g.shape)
    ihi = np.clip(g.index_of(hi)[0] + 2, 0, g.shape)
    if np.any(ihi <= ilo):
        return np.empty((0, 3), dtype=np.int64)
    d = vmap.dense(ilo, ihi)
    return np.argwhere(d == state).astype(np.int64) + ilo


def soundness_violations(vmap: VoxelMap, solids: Sequence[Solid]) -> int:
    """Empty voxels whose centre lies inside any solid."""
    bad = 0
    for s in solids:
        ijk = _voxels_near(vmap, s, State.EMPTY)
        if len(ijk):
            bad += int(np.count_nonzero(
                s.signed_distance(vmap.grid.centers(ijk), cap=1e-9) < 0.0))
    return bad


def strict_soundness_violations(vmap: VoxelMap, solids: Sequence[Solid]) -> int:
    """Empty voxels with any of 27 probe points inside a solid.

    The probes are the centre, corners, edge and face midpoints of the voxel: a
    stronger check than :func:`soundness_violations`.
    """
    offsets = np.array(np.meshgrid(*[[-0.5, 0.0, 0.5]] * 3)).reshape(3, -1).T
    bad = 0
    for s in solids:
        ijk = _voxels_near(vmap, s, State.EMPTY)
        if not len(ijk):
            continue
        c = vmap.grid.centers(ijk)
        # a voxel whose centre is farther than its half diagonal cannot hold the solid
        near = s.signed_distance(c, cap=vmap.resolution) < 0.8660254037844387 * vmap.resolution
        c = c[near]
        if not len(c):
            continue
        probes = (c[:, None, :] + offsets[None] * vmap.resolution).reshape(-1, 3)
        inside = (s.signed_distance(probes, cap=1e-9) < 0.0).reshape(len(c), -1).any(axis=1)
        bad += int(np.count_nonzero(inside))
    return bad
