"""Exports of a map for the tools grasp planners read.

- OctoMap ``.bt`` (binary, maximum likelihood) and ``.ot`` (full), through
  octomap-python, for ROS/MoveIt and octovis: Empty voxels are free; Contact,
  PossibleContact and Unexplored voxels of the target volume are occupied (what
  is not known free is an obstacle); space outside the target volume is
  unknown. The map's voxels are OctoMap's leaves when the map's origin lies on
  the resolution grid, which :meth:`Grid.from_bounds` ensures (it snaps the
  origin); otherwise the export refuses.
- Meshes (``.ply``, ``.obj`` via trimesh): the conservative outer bound of the
  object (the boundary of the non-Empty region) and the localized surface (the
  boundary of the Contact voxels), as voxel faces.
- A point cloud with normals (``.ply``) of the Contact voxel centres, each with
  the normal of the localized contact set that holds it.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from explorer.exceptions import InvalidInputError, TargetVolumeError
from explorer.io.map_io import load_map, sets_from_arrays
from explorer.io.safe_write import atomic_write, check_destination, check_folder
from explorer.map.voxel_map import State, VoxelMap
from explorer.sweeping.contact_sets import ContactSet, SetStatus

#: Largest target volume [voxels] an OctoMap export enumerates.
MAX_EXPORT_VOXELS = 64_000_000
FORMATS = ("bt", "ot", "bound.ply", "bound.obj", "surface.ply", "surface.obj", "points.ply")


def _aligned(vmap: VoxelMap) -> None:
    o = vmap.grid.origin_array / vmap.resolution
    if np.any(np.abs(o - np.rint(o)) > 1e-6):
        raise InvalidInputError(
            f"map origin {vmap.grid.origin} is not a multiple of the resolution "
            f"{vmap.resolution} m, so its voxels are not OctoMap's; re-grid the map first"
        )


def to_octree(vmap: VoxelMap) -> Any:
    """An ``octomap.OcTree``: Empty free, other target voxels occupied, outside unknown.

    Every voxel is updated exactly once, so a node's occupancy probability is
    the sensor model's hit (0.7) or miss (0.4) value and its classification
    matches the map exactly.
    """
    import octomap

    _aligned(vmap)
    g = vmap.grid
    n = int(np.prod(g.shape))
    if n > MAX_EXPORT_VOXELS:
        raise TargetVolumeError(
            f"an OctoMap export enumerates the target: {n:.3g} voxels exceed "
            f"{MAX_EXPORT_VOXELS:.3g}"
        )
    tree = octomap.OcTree(vmap.resolution)
    states = vmap.dense()
    # slab by slab along x to bound the memory of the point arrays
    for i in range(g.shape[0]):
        slab = states[i]
        jk = np.argwhere(np.ones(slab.shape, dtype=bool))
        ijk = np.column_stack([np.full(len(jk), i), jk])
        free = slab.reshape(-1) == State.EMPTY
        c = g.centers(ijk)
        if np.any(free):
            tree.updateNodes(c[free], False)
        if np.any(~free):
            tree.updateNodes(c[~free], True)
    return tree


def octree_binary_data(tree: Any) -> bytes:
    """The tree data of a ``.bt`` without its text header (what fcl.OcTree reads)."""
    blob: bytes = tree.writeBinary()
    marker = b"\ndata\n"
    at = blob.find(marker)
    if at < 0:
        raise RuntimeError("octomap's binary output has no 'data' line")
    return blob[at + len(marker) :]


def classify_with_octree(tree: Any, points: NDArray[np.float64]) -> NDArray[np.uint8]:
    """0 unknown, 1 free, 2 occupied for each point, read from an OctoMap."""
    out = np.zeros(len(points), dtype=np.uint8)
    for r, p in enumerate(np.asarray(points, dtype=np.float64)):
        node = tree.search(p)
        try:
            occupied = tree.isNodeOccupied(node)
        except Exception:  # octomap-python raises for a missing (unknown) node
            continue
        out[r] = 2 if occupied else 1
    return out


def _face_mesh(mask: NDArray[np.bool_], origin: NDArray[np.float64], res: float) -> Any:
    """Watertight mesh of the faces between ``mask`` voxels and the rest (or the outside)."""
    import trimesh

    padded = np.pad(mask, 1)
    verts: list[NDArray] = []
    faces: list[NDArray] = []
    corner = np.array(np.meshgrid([0, 1], [0, 1], [0, 1], indexing="ij")).reshape(3, -1).T
    quads = {  # per axis and side: the 4 cube corners of that face, counter-clockwise outwards
        (0, -1): [0, 1, 3, 2], (0, 1): [4, 6, 7, 5],
        (1, -1): [0, 4, 5, 1], (1, 1): [2, 3, 7, 6],
        (2, -1): [0, 2, 6, 4], (2, 1): [1, 5, 7, 3],
    }  # fmt: skip
    n_verts = 0
    for (axis, side), quad in quads.items():
        shifted = np.roll(padded, -side, axis=axis)
        face = padded & ~shifted
        ijk = np.argwhere(face[1:-1, 1:-1, 1:-1])
        if not len(ijk):
            continue
        c = corner[quad]  # (4, 3)
        v = (ijk[:, None, :] + c[None]).reshape(-1, 3) * res + origin
        base = n_verts + 4 * np.arange(len(ijk))[:, None]
        faces.append(np.concatenate([base + np.array([0, 1, 2]), base + np.array([0, 2, 3])]))
        verts.append(v)
        n_verts += len(v)
    if not verts:
        return trimesh.Trimesh()
    mesh = trimesh.Trimesh(np.concatenate(verts), np.concatenate(faces), process=True)
    return mesh


def bound_mesh(vmap: VoxelMap) -> Any:
    """The conservative outer bound: the surface of the target's non-Empty region."""
    return _face_mesh(vmap.dense() != State.EMPTY, vmap.grid.origin_array, vmap.resolution)


def surface_mesh(vmap: VoxelMap) -> Any:
    """The localized surface: the surface of the Contact voxels."""
    return _face_mesh(vmap.dense() == State.CONTACT, vmap.grid.origin_array, vmap.resolution)


def contact_points(
    vmap: VoxelMap, sets: Sequence[ContactSet]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Contact voxel centres and the normal of the first localized set holding each."""
    ijk = vmap.voxels_in_state(State.CONTACT)
    g = vmap.grid
    keys = g.linear(ijk)
    normals = np.full((len(keys), 3), np.nan)
    for s in sets:
        if s.status is not SetStatus.LOCALIZED or s.normal is None:
            continue
        hit = np.isin(keys, s.voxels) & np.isnan(normals[:, 0])
        normals[hit] = s.normal
    return g.centers(ijk), normals


def _ply_points(points: NDArray, normals: NDArray) -> bytes:
    header = (
        "ply\nformat ascii 1.0\ncomment Contact voxel centres [m] and object surface normals\n"
        f"element vertex {len(points)}\n"
        "property float x\nproperty float y\nproperty float z\n"
        "property float nx\nproperty float ny\nproperty float nz\nend_header\n"
    )
    body = "".join(
        f"{p[0]:.6f} {p[1]:.6f} {p[2]:.6f} {n[0]:.6f} {n[1]:.6f} {n[2]:.6f}\n"
        for p, n in zip(points, np.nan_to_num(normals), strict=True)
    )
    return (header + body).encode()


def export_map(map_path: str | Path, fmt: str, out: str | Path | None = None) -> Path:
    """Export the ``map.npz`` at ``map_path`` in format ``fmt``; returns the file written.

    Raises:
        InvalidInputError: an unknown format (the message lists them).
        MapFormatError: the file is not a valid ``voxel-map/1`` map.
    """
    if fmt not in FORMATS:
        raise InvalidInputError(f"unknown export format {fmt!r}; formats: {', '.join(FORMATS)}")
    src = Path(map_path)
    dest = Path(out) if out is not None else src.with_name(f"{src.stem}.{fmt}")
    check_folder(dest.parent)
    check_destination(dest)  # before any work: a symlink, folder or device is never replaced
    vmap, arrays = load_map(map_path)
    writer: Callable[[Any], object]
    if fmt in ("bt", "ot"):
        tree = to_octree(vmap)
        blob: bytes = tree.writeBinary() if fmt == "bt" else tree.write()
        writer = lambda f: f.write(blob)  # noqa: E731
    elif fmt in ("bound.ply", "bound.obj", "surface.ply", "surface.obj"):
        mesh = bound_mesh(vmap) if fmt.startswith("bound") else surface_mesh(vmap)
        kind = fmt.split(".")[1]
        data = mesh.export(file_type=kind)
        payload = data.encode() if isinstance(data, str) else data
        writer = lambda f: f.write(payload)  # noqa: E731
    else:
        pts, normals = contact_points(vmap, sets_from_arrays(arrays, SetStatus.LOCALIZED))
        payload = _ply_points(pts, normals)
        writer = lambda f: f.write(payload)  # noqa: E731
    atomic_write(dest, writer)
    return dest
