"""Plain vectorised numpy twins of the sweep kernels (the reference and a benchmark peer).

:func:`inside_voxels` enumerates the voxels a link empties with the predicates of
:class:`explorer.map.link_voxels.LinkVoxelizer`; :class:`DenseReferenceMap` applies
them to a dense ``uint8`` grid, the way one would without a sparse tree.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from explorer.map import tree
from explorer.map.link_voxels import LinkVoxelizer
from explorer.map.voxel_map import Grid, candidate_box


def box_indices(lo: NDArray[np.int64], hi: NDArray[np.int64]) -> NDArray[np.int64]:
    """All indices lo <= ijk < hi as an (n, 3) array."""
    axes = [np.arange(lo[a], hi[a]) for a in range(3)]
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)


def inside_voxels(grid: Grid, link: LinkVoxelizer, T: NDArray[np.float64]) -> NDArray[np.int64]:
    """Indices (n, 3) of the voxels wholly inside the shrunk link at pose ``T``."""
    lo, hi = candidate_box(grid, link, T)
    ijk = box_indices(lo, hi)
    if len(ijk) == 0:
        return ijk
    R = np.ascontiguousarray(T[:3, :3])
    p = np.ascontiguousarray(T[:3, 3])
    return ijk[link.inside(R, p, grid.centers(ijk))]


class DenseReferenceMap:
    """A dense uint8 voxel grid swept with numpy: the reference and the numpy peer."""

    def __init__(self, grid: Grid) -> None:
        self.grid = grid
        self.states = np.zeros(grid.shape, dtype=np.uint8)

    def sweep(self, link: LinkVoxelizer, T: NDArray[np.float64]) -> int:
        """Empty the voxels inside ``link`` at ``T``; returns how many changed."""
        ijk = inside_voxels(self.grid, link, T)
        view = self.states[ijk[:, 0], ijk[:, 1], ijk[:, 2]]
        changed = int(np.count_nonzero(view != tree.EMPTY))
        self.states[ijk[:, 0], ijk[:, 1], ijk[:, 2]] = tree.EMPTY
        return changed
