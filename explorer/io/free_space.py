"""The free space of a map, for grasp and motion planners.

Only Empty voxels are known free. Everything else — Unexplored,
PossibleContact and Contact voxels, and all space outside the target volume —
is treated as an obstacle (conservative: what is not known free may hold the
object). :class:`FreeSpace` answers point queries, distances to the nearest
obstacle voxel, and gives a python-fcl collision object; all read one map.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from explorer.exceptions import TargetVolumeError
from explorer.io.map_io import load_map
from explorer.map.voxel_map import State, VoxelMap
from planners.edt import distance_to_mask

#: Largest target [voxels] for which :meth:`FreeSpace.clearance` builds its distance field.
MAX_DENSE_VOXELS = 128_000_000
_SQRT3_2 = 0.8660254037844386


class FreeSpace:
    """Queries on the known-free space of a :class:`VoxelMap`.

    Args:
        vmap: the map (it is read, not copied: later sweeps change the answers,
            except :meth:`clearance`, whose distance field is built once).
    """

    def __init__(self, vmap: VoxelMap) -> None:
        self.map = vmap
        self._distance: NDArray[np.float64] | None = None

    @classmethod
    def from_map(cls, vmap: VoxelMap) -> FreeSpace:
        """Free space of ``vmap``."""
        return cls(vmap)

    @classmethod
    def load(cls, path: str | Path) -> FreeSpace:
        """Free space of the ``map.npz`` at ``path`` (validated; see :func:`load_map`)."""
        return cls(load_map(path)[0])

    def is_free(self, points: ArrayLike) -> NDArray[np.bool_]:
        """True where a world point [m] lies in an Empty voxel (False outside the target)."""
        return self.map.states_at_points(np.asarray(points, dtype=np.float64).reshape(-1, 3)) == (
            State.EMPTY
        )

    def _field(self) -> NDArray[np.float64]:
        if self._distance is None:
            g = self.map.grid
            if int(np.prod(g.shape)) > MAX_DENSE_VOXELS:
                raise TargetVolumeError(
                    f"clearance needs a distance field over {g.shape} voxels, more than "
                    f"{MAX_DENSE_VOXELS:.3g}; use a coarser map"
                )
            blocked = np.ones(tuple(s + 2 for s in g.shape), dtype=bool)  # a shell outside
            blocked[1:-1, 1:-1, 1:-1] = self.map.dense() != State.EMPTY
            self._distance = distance_to_mask(blocked, g.resolution)
        return self._distance

    def clearance(self, points: ArrayLike) -> NDArray[np.float64]:
        """Lower bound [m] on the distance from each point to the nearest obstacle voxel.

        The distance field holds, for each voxel, the distance between its centre
        and the nearest obstacle voxel's centre; a point's clearance is that of
        its voxel less the point's offset from the centre and a voxel's half
        diagonal, floored at 0 (0 for points in obstacle voxels or outside the
        target). It is never above the true distance and at most about two voxel
        edges below it.
        """
        p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        g = self.map.grid
        field = self._field()
        ijk = g.index_of(p)
        out = np.zeros(len(p))
        ok = g.in_grid(ijk)
        if np.any(ok):
            idx = ijk[ok]
            d = field[idx[:, 0] + 1, idx[:, 1] + 1, idx[:, 2] + 1]
            off = np.linalg.norm(p[ok] - g.centers(idx), axis=1)
            out[ok] = np.maximum(d - off - g.resolution * _SQRT3_2, 0.0)
        return out

    def octree(self) -> Any:
        """An ``octomap.OcTree`` of the map (see :func:`explorer.io.export.to_octree`)."""
        from explorer.io.export import to_octree

        return to_octree(self.map)

    def collision_object(self) -> Any:
        """A ``fcl.CollisionObject`` whose geometry is the map's obstacle voxels.

        Built from the same OctoMap as the ``.bt`` export: obstacle voxels of the
        target volume are occupied nodes; space outside the target is unknown,
        which fcl does not collide with — keep queries inside the target volume,
        or test them with :meth:`is_free` first.
        """
        import fcl

        from explorer.io.export import octree_binary_data

        data = octree_binary_data(self.octree())
        # python-fcl converts its argument to a C++ vector<char>: pass signed bytes, since
        # a bytes object's values above 127 overflow that conversion
        tree = fcl.OcTree(self.map.resolution, np.frombuffer(data, dtype=np.int8).tolist())
        return fcl.CollisionObject(tree, fcl.Transform())
