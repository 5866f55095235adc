"""Figures of a map against known geometry (for metrics and tests; never the agent).

The truth is a list of :class:`Solid` (a shape at a world pose): the object, and
the table if it is inside the target volume.

- ``contact_error_*_mm``: the paper's error — for each Contact voxel, the
  distance from its centre to the nearest true surface, minus half a voxel
  edge (floored at 0); max and mean, in [mm].
- ``soundness_violations``: Empty voxels whose centre lies inside a solid.
- ``coverage``: fraction of the object's surface (area-uniform samples, those
  inside the target volume and above the table top) whose voxel, or one of
  its 26 neighbours, is Contact.
- ``free_coverage``: fraction of the target volume's free voxels (centre outside
  every solid) that are Empty.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import trimesh
from numpy.typing import NDArray

from explorer.map.voxel_map import State, VoxelMap
from robots.poses import as_pose, invert, transform_points
from robots.shapes import Box, Shape


@dataclass(frozen=True, eq=False)
class Solid:
    """A true solid: ``shape`` placed at world ``pose`` (4x4)."""

    shape: Shape
    pose: NDArray[np.float64]
    name: str = "object"

    def __post_init__(self) -> None:
        object.__setattr__(self, "pose", as_pose(self.pose, f"pose of {self.name}"))

    def signed_distance(self, points: NDArray[np.float64]) -> NDArray[np.float64]:
        """Signed distance [m] of world points to the solid's surface."""
        return self.shape.signed_distance(transform_points(invert(self.pose), points))

    def world_bounds(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """World AABB [m]."""
        lo, hi = self.shape.local_bounds()
        corners = np.array(np.meshgrid(*zip(lo, hi, strict=True))).reshape(3, -1).T
        w = transform_points(self.pose, corners)
        return w.min(axis=0), w.max(axis=0)


def table_solid(top_z: float = 0.0, size: float = 4.0, thickness: float = 0.05) -> Solid:
    """The table as a solid slab whose top face is at ``top_z`` [m]."""
    pose = np.eye(4)
    pose[2, 3] = top_z - 0.5 * thickness
    return Solid(Box((size, size, thickness)), pose, "table")


def surface_distance(solids: Sequence[Solid], points: NDArray[np.float64]) -> NDArray:
    """Distance [m] from each point to the surface of the union of ``solids``.

    Exact outside every solid; inside, the largest depth below a containing
    solid's surface (a lower bound on the true distance where solids overlap).
    """
    sd = np.stack([s.signed_distance(points) for s in solids])
    outside = np.all(sd >= 0.0, axis=0)
    return np.where(outside, sd.min(axis=0), np.max(np.where(sd < 0, -sd, 0.0), axis=0))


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
            bad += int(np.count_nonzero(s.signed_distance(vmap.grid.centers(ijk)) < 0.0))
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
        near = s.signed_distance(c) < 0.8660254037844387 * vmap.resolution
        c = c[near]
        if not len(c):
            continue
        probes = (c[:, None, :] + offsets[None] * vmap.resolution).reshape(-1, 3)
        inside = (s.signed_distance(probes) < 0.0).reshape(len(c), -1).any(axis=1)
        bad += int(np.count_nonzero(inside))
    return bad


def contact_errors_mm(vmap: VoxelMap, solids: Sequence[Solid]) -> NDArray[np.float64]:
    """The paper's error [mm] of every Contact voxel."""
    ijk = vmap.voxels_in_state(State.CONTACT)
    if not len(ijk):
        return np.empty(0)
    d = surface_distance(solids, vmap.grid.centers(ijk)) - 0.5 * vmap.resolution
    return 1000.0 * np.maximum(d, 0.0)


def surface_samples(solid: Solid, count: int = 20000, seed: int = 0) -> NDArray[np.float64]:
    """Area-uniform world points on the solid's surface (deterministic for a seed)."""
    tm: trimesh.Trimesh = solid.shape.to_trimesh()
    pts, _ = trimesh.sample.sample_surface(tm, count, seed=seed)
    return transform_points(solid.pose, np.asarray(pts))


def coverage(
    vmap: VoxelMap, obj: Solid, table_z: float | None = 0.0, count: int = 20000, seed: int = 0
) -> float | None:
    """Fraction of the object's reachable surface next to Contact voxels; None if none."""
    pts = surface_samples(obj, count, seed)
    g = vmap.grid
    ijk = g.index_of(pts)
    keep = g.in_grid(ijk)
    if table_z is not None:
        keep &= pts[:, 2] > table_z + g.resolution
    ijk = ijk[keep]
    if not len(ijk):
        return None
    hit = np.zeros(len(ijk), dtype=bool)
    offsets = np.array(np.meshgrid(*[[-1, 0, 1]] * 3)).reshape(3, -1).T
    for o in offsets:
        q = ijk + o
        ok = g.in_grid(q)
        s = np.zeros(len(q), dtype=np.uint8)
        s[ok] = vmap.states_at(q[ok])
        hit |= s == State.CONTACT
    return float(hit.mean())


def free_coverage(vmap: VoxelMap, solids: Sequence[Solid]) -> float:
    """Fraction of free voxels in the target volume that are Empty."""
    counts = vmap.counts()
    occupied = 0
    for s in solids:
        lo, hi = s.world_bounds()
        g = vmap.grid
        ilo = np.clip(g.index_of(lo)[0], 0, g.shape)
        ihi = np.clip(g.index_of(hi)[0] + 1, 0, g.shape)
        if np.any(ihi <= ilo):
            continue
        ijk = np.stack(
            np.meshgrid(*[np.arange(ilo[a], ihi[a]) for a in range(3)], indexing="ij"), axis=-1
        ).reshape(-1, 3)
        occupied += int(np.count_nonzero(s.signed_distance(g.centers(ijk)) < 0.0))
    total = int(np.prod(vmap.grid.shape))
    free = total - occupied
    return float(counts[State.EMPTY] / free) if free > 0 else 0.0


def map_metrics(
    vmap: VoxelMap, obj: Solid, table_z: float | None = 0.0
) -> dict[str, float | int | None]:
    """The map-derived part of ``episode.json``'s metrics."""
    solids = [obj] if table_z is None else [obj, table_solid(table_z)]
    err = contact_errors_mm(vmap, solids)
    return {
        "soundness_violations": soundness_violations(vmap, solids),
        "contact_error_max_mm": float(err.max()) if len(err) else None,
        "contact_error_mean_mm": float(err.mean()) if len(err) else None,
        "coverage": coverage(vmap, obj, table_z),
        "free_coverage": free_coverage(vmap, [obj]),
        "contact_voxels": len(err),
        "map_nodes": vmap.node_count(),
        "map_bytes": vmap.nbytes,
    }
