"""Figures of a map against known geometry (for metrics and tests; never the agent).

The truth is a list of :class:`~explorer.evaluation.solids.Solid` (a shape at a world
pose): the object, and the table if it is inside the target volume.

- ``soundness_violations``: Empty voxels whose cube holds a part of a solid deeper than
  0.05 mm (:func:`~explorer.evaluation.soundness.cube_soundness_violations`); a grasp
  planner trusts the whole cube. ``soundness_violations_centre``: Empty voxels whose centre
  lies inside a solid (the weaker count reported before).
- ``contact_error_*_mm``: the paper's error — for each Contact voxel, the distance from its
  centre to the nearest true surface, minus half a voxel edge (floored at 0); max, mean and
  95th percentile, in [mm].
- ``coverage``: fraction of the object's surface (area-uniform samples, those inside the
  target volume and above the table top) whose voxel, or one of its 26 neighbours, is Contact.
- ``coverage_5mm``: fraction of the object's surface samples more than 2 mm above the table
  that lie within 5 mm of a Contact voxel's centre (the measure AcTExplore reports);
  ``coverage_5mm_bound`` counts PossibleContact voxels too (an outer bound found there).
- ``free_coverage``: fraction of the target volume's free voxels (centre outside every solid)
  that are Empty.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from explorer.evaluation.solids import Solid, surface_distance, surface_samples, table_solid
from explorer.evaluation.soundness import cube_soundness_violations, soundness_violations
from explorer.map.voxel_map import Grid, State, VoxelMap
from planners.edt import distance_to_mask

#: ``coverage_5mm``'s distance [m] from a surface point to a Contact voxel's centre.
COVERAGE_DISTANCE = 0.005
#: ``coverage_5mm``'s band [m] over the table whose surface points are not counted.
TABLE_BAND = 0.002
_SQRT3_2 = 0.8660254037844386


def contact_errors_mm(vmap: VoxelMap, solids: Sequence[Solid]) -> NDArray[np.float64]:
    """The paper's error [mm] of every Contact voxel."""
    ijk = vmap.voxels_in_state(State.CONTACT)
    if not len(ijk):
        return np.empty(0)
    d = surface_distance(solids, vmap.grid.centers(ijk)) - 0.5 * vmap.resolution
    return 1000.0 * np.maximum(d, 0.0)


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


class CoverageScorer:
    """:func:`coverage` of many sets of Contact voxels in one grid, against one solid.

    The surface samples and their neighbouring voxels are found once; each call then only
    looks its Contact voxels up (the compare table scores one set per simulated second).
    Equal to :func:`coverage` of a map whose Contact voxels are the given ones (tested).

    Args:
        grid: the map's grid.
        obj: the solid.
        table_z, count, seed: as :func:`coverage`.
    """

    def __init__(self, grid: Grid, obj: Solid, table_z: float | None = 0.0,
                 count: int = 20000, seed: int = 0) -> None:
        self.grid = grid
        pts = surface_samples(obj, count, seed)
        ijk = grid.index_of(pts)
        keep = grid.in_grid(ijk)
        if table_z is not None:
            keep &= pts[:, 2] > table_z + grid.resolution
        ijk = ijk[keep]
        self.samples = len(ijk)
        offsets = np.array(np.meshgrid(*[[-1, 0, 1]] * 3)).reshape(3, -1).T
        # for each neighbour offset: which samples have it in the grid, and its key
        self._lookups = []
        for o in offsets:
            q = ijk + o
            ok = grid.in_grid(q)
            self._lookups.append((np.flatnonzero(ok), grid.linear(q[ok])))
        self._mark = np.zeros(int(np.prod(grid.shape)), dtype=bool)

    def __call__(self, contact_ijk: NDArray[np.int64]) -> float | None:
        """Coverage with Contact voxels ``contact_ijk`` (n, 3); None if no sample counts."""
        if not self.samples:
            return None
        ijk = np.asarray(contact_ijk, dtype=np.int64).reshape(-1, 3)
        keys = self.grid.linear(ijk[self.grid.in_grid(ijk)])
        mark = self._mark
        mark[keys] = True
        try:
            hit = np.zeros(self.samples, dtype=bool)
            for rows, lin in self._lookups:
                hit[rows] |= mark[lin]
        finally:
            mark[keys] = False
        return float(hit.mean())


def coverage_within(vmap: VoxelMap, obj: Solid, states: Sequence[int],
                    table_z: float | None = 0.0, distance: float = COVERAGE_DISTANCE,
                    band: float = TABLE_BAND, count: int = 20000, seed: int = 0) -> float | None:
    """Fraction of the object's surface samples within ``distance`` [m] of a voxel in ``states``.

    Samples are area-uniform on the surface, those more than ``band`` [m] above the table
    counted (None if there are none). Exact: the distance transform of the voxels in
    ``states`` decides every sample it can (a sample lies within ``sqrt(3)/2`` voxel of its
    voxel's centre), and the rest are measured against the voxel centres near them.
    """
    pts = surface_samples(obj, count, seed)
    if table_z is not None:
        pts = pts[pts[:, 2] > table_z + band]
    if not len(pts):
        return None
    g = vmap.grid
    mask = np.isin(vmap.dense(), np.asarray(states, dtype=np.uint8))
    if not mask.any():
        return 0.0
    D = distance_to_mask(mask, g.resolution)  # centre to nearest marked centre [m]
    ijk = np.clip(g.index_of(pts), 0, np.asarray(g.shape) - 1)
    off = np.linalg.norm(pts - g.centers(ijk), axis=1)  # 0 .. sqrt(3)/2 voxel inside the grid
    d = D[ijk[:, 0], ijk[:, 1], ijk[:, 2]]
    hit = d + off <= distance
    unsure = np.flatnonzero(~hit & (d - off <= distance))
    reach = int(np.ceil(distance / g.resolution + _SQRT3_2)) + 1
    for i in unsure:
        lo = np.maximum(ijk[i] - reach, 0)
        hi = np.minimum(ijk[i] + reach + 1, g.shape)
        near = np.argwhere(mask[lo[0]:hi[0], lo[1]:hi[1], lo[2]:hi[2]]) + lo
        hit[i] = bool(len(near)) and float(
            np.min(np.linalg.norm(g.centers(near) - pts[i], axis=1))) <= distance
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
        occupied += int(np.count_nonzero(s.signed_distance(g.centers(ijk), cap=1e-9) < 0.0))
    total = int(np.prod(vmap.grid.shape))
    free = total - occupied
    return float(counts[State.EMPTY] / free) if free > 0 else 0.0


#: The metrics that need the true solid (None in ``episode.json`` for a URDF object).
SOLID_METRICS = (
    "soundness_violations",
    "soundness_violations_centre",
    "contact_error_max_mm",
    "contact_error_mean_mm",
    "contact_error_p95_mm",
    "coverage",
    "coverage_5mm",
    "coverage_5mm_bound",
    "free_coverage",
)


def map_metrics(
    vmap: VoxelMap, obj: Solid, table_z: float | None = 0.0
) -> dict[str, float | int | None]:
    """The map-derived part of ``episode.json``'s metrics (:data:`SOLID_METRICS` and the size)."""
    solids = [obj] if table_z is None else [obj, table_solid(table_z)]
    err = contact_errors_mm(vmap, solids)
    return {
        "soundness_violations": cube_soundness_violations(vmap, solids),
        "soundness_violations_centre": soundness_violations(vmap, solids),
        "contact_error_max_mm": float(err.max()) if len(err) else None,
        "contact_error_mean_mm": float(err.mean()) if len(err) else None,
        "contact_error_p95_mm": float(np.percentile(err, 95)) if len(err) else None,
        "coverage": coverage(vmap, obj, table_z),
        "coverage_5mm": coverage_within(vmap, obj, (State.CONTACT,), table_z),
        "coverage_5mm_bound": coverage_within(
            vmap, obj, (State.CONTACT, State.POSSIBLE_CONTACT), table_z),
        "free_coverage": free_coverage(vmap, [obj]),
        "contact_voxels": len(err),
        "map_nodes": vmap.node_count(),
        "map_bytes": vmap.nbytes,
    }
