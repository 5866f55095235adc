"""The voxel map: the sparse tree, its compiled kernels and their numpy twins.

Also the rasterisation of finger links into voxels (:class:`LinkVoxelizer`). The lowest
layer of :mod:`explorer`: it imports nothing of explorer's but :mod:`explorer.exceptions`.
"""

from typing import TYPE_CHECKING

from planners.plugins import lazy_exports

if TYPE_CHECKING:
    from explorer.map.kernels_ref import DenseReferenceMap, inside_voxels
    from explorer.map.link_voxels import LinkVoxelizer
    from explorer.map.voxel_map import Grid, State, SweepResult, VoxelMap, candidate_box

__all__ = [
    "DenseReferenceMap",
    "Grid",
    "LinkVoxelizer",
    "State",
    "SweepResult",
    "VoxelMap",
    "candidate_box",
    "inside_voxels",
]

__getattr__, __dir__ = lazy_exports(__name__, {
    "DenseReferenceMap": "explorer.map.kernels_ref:DenseReferenceMap",
    "Grid": "explorer.map.voxel_map:Grid",
    "LinkVoxelizer": "explorer.map.link_voxels:LinkVoxelizer",
    "State": "explorer.map.voxel_map:State",
    "SweepResult": "explorer.map.voxel_map:SweepResult",
    "VoxelMap": "explorer.map.voxel_map:VoxelMap",
    "candidate_box": "explorer.map.voxel_map:candidate_box",
    "inside_voxels": "explorer.map.kernels_ref:inside_voxels",
})
