"""Surface points of a map: its localized contact sets with their normals, off the table.

Step 1 of grasp planning: the localized contact sets (``set_status`` 1) with a
finite normal give the centroid of their voxels and their outward normal; so do the
patches the sweeper closed as bounding surfaces (``set_status`` 2 with a finite
``set_spans``: a sheet or a line on the surface, within the span threshold, that the
radius rule does not call Contact; the object touches it, and lies behind it). Sets
the strategy closed because nothing narrowed them (no span) are not used. Sets
at the table (centroid within ``table_clearance`` of the table top, or normal
within 30 deg of up near it) are not the object and are skipped.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from explorer.exceptions import InvalidInputError, MapFormatError
from explorer.grasping.options import GraspOptions
from explorer.io.map_io import SCHEMA, load_map
from explorer.map.voxel_map import VoxelMap

#: ``set_status`` of a localized contact set.
LOCALIZED = 1
#: ``set_status`` of a bounding surface (a patch, when its ``set_spans`` is finite).
BOUNDING = 2


@dataclass(frozen=True)
class SurfacePoint:
    """A localized contact set as a point of the object's surface.

    Attributes:
        set_id: index of the set in the map's ``set_*`` arrays.
        position: centroid [m] (world) of its voxels.
        normal: estimated outward unit normal of the surface.
        voxels: voxels in the set.
    """

    set_id: int
    position: tuple[float, float, float]
    normal: tuple[float, float, float]
    voxels: int


def vec3(v: ArrayLike) -> tuple[float, float, float]:
    """A 3-vector as a tuple of floats (how points and directions are stored)."""
    a = np.asarray(v, dtype=np.float64).reshape(3)
    return (float(a[0]), float(a[1]), float(a[2]))


def read_map(source: str | Path | VoxelMap, arrays: Mapping[str, NDArray] | None = None
             ) -> tuple[VoxelMap, Mapping[str, NDArray]]:
    """A map and its ``set_*`` arrays: from a ``map.npz`` path, or a map with its ``arrays``.

    Raises:
        InvalidInputError: ``source`` is neither a path nor a map.
        MapFormatError: not a ``voxel-map/1`` ``.npz`` (another schema, an unknown
            format, unreadable).
    """
    if isinstance(source, VoxelMap):
        return source, (arrays or {})
    if not isinstance(source, str | Path):
        raise InvalidInputError(f"a map is a path to map.npz or a VoxelMap, got {type(source)}")
    p = Path(source)
    if p.suffix.lower() != ".npz":
        raise MapFormatError(
            f"{p}: unknown map format {p.suffix or '(no suffix)'!r}; expected a {SCHEMA} .npz"
        )
    return load_map(p)


def localized_surface(
    vmap: VoxelMap, arrays: Mapping[str, NDArray], options: GraspOptions | None = None
) -> tuple[list[SurfacePoint], int]:
    """The localized sets and patches of a map as surface points, and how many lay on the table.

    Raises:
        MapFormatError: the ``set_*`` arrays are inconsistent.
    """
    opt = options or GraspOptions()
    keys = ("set_status", "set_offsets", "set_voxels", "set_normals")
    if not all(k in arrays for k in keys):
        return [], 0
    status = np.asarray(arrays["set_status"]).reshape(-1)
    offsets = np.asarray(arrays["set_offsets"]).reshape(-1)
    voxels = np.asarray(arrays["set_voxels"]).reshape(-1)
    normals = np.asarray(arrays["set_normals"], dtype=np.float64).reshape(-1, 3)
    spans = np.asarray(arrays.get("set_spans", np.full(len(status), np.nan)),
                       dtype=np.float64).reshape(-1)
    n = len(status)
    if (len(offsets) != n + 1 or len(normals) != n or len(spans) != n
            or (n and offsets[-1] != len(voxels))):
        raise MapFormatError(
            f"contact-set arrays disagree: {n} statuses, {len(offsets)} offsets, "
            f"{len(normals)} normals, {len(voxels)} voxels"
        )
    g = vmap.grid
    total = int(np.prod(np.asarray(g.shape, dtype=np.int64)))
    out: list[SurfacePoint] = []
    on_table = 0
    for i in range(n):
        nrm = normals[i]
        keys_i = voxels[offsets[i]:offsets[i + 1]]
        patch = status[i] == BOUNDING and np.isfinite(spans[i])
        if (status[i] != LOCALIZED and not patch) or len(keys_i) == 0 \
                or not np.all(np.isfinite(nrm)):
            continue
        if np.any(keys_i < 0) or np.any(keys_i >= total):
            raise MapFormatError(f"contact set {i} has voxel keys outside the target grid")
        c = g.centers(g.unlinear(keys_i)).mean(axis=0)
        nrm = nrm / np.linalg.norm(nrm)
        low = c[2] - opt.table_height
        if low < opt.table_clearance or (low < 4 * opt.table_clearance and nrm[2] > 0.866):
            on_table += 1
            continue
        out.append(SurfacePoint(i, vec3(c), vec3(nrm), len(keys_i)))
    return out, on_table
