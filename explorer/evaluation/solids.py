"""True solids for the metrics (ground truth; the agent never sees them): a shape at a pose."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import trimesh
from numpy.typing import NDArray

from robots.poses import as_pose, invert, make_pose, rotation_about, transform_points
from robots.shapes import Box, Cylinder, Mesh, Shape, Sphere


@dataclass(frozen=True, eq=False)
class Solid:
    """A true solid: ``shape`` placed at world ``pose`` (4x4)."""

    shape: Shape
    pose: NDArray[np.float64]
    name: str = "object"

    def __post_init__(self) -> None:
        object.__setattr__(self, "pose", as_pose(self.pose, f"pose of {self.name}"))

    def signed_distance(self, points: NDArray[np.float64], cap: float | None = None
                        ) -> NDArray[np.float64]:
        """Signed distance [m] of world points to the solid's surface.

        With ``cap`` [m], a mesh may report a distance beyond it as ``cap`` (the sign
        stays exact): a query that only compares with a small threshold goes faster.
        """
        local = transform_points(invert(self.pose), points)
        if cap is not None and isinstance(self.shape, Mesh):
            return self.shape.signed_distance(local, cap)
        return self.shape.signed_distance(local)

    def world_bounds(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """World AABB [m]."""
        lo, hi = self.shape.local_bounds()
        corners = np.array(np.meshgrid(*zip(lo, hi, strict=True))).reshape(3, -1).T
        w = transform_points(self.pose, corners)
        return w.min(axis=0), w.max(axis=0)


def placed_solid(placement: Mapping[str, Any]) -> Solid | None:
    """The solid of an ``episode.json`` object placement (None for a URDF: no solid known).

    The placement is DESIGN.md's form: the shape's frame at ``position`` [m], turned by
    ``yaw`` [rad] about z, dimensions already scaled as the episode placed it.
    """
    from sim.objects import build_shape

    shape = build_shape(placement)
    if shape is None:
        return None
    R = rotation_about([0.0, 0.0, 1.0], float(placement.get("yaw", 0.0)))
    return Solid(shape, make_pose(R, placement["position"]), str(placement.get("kind")))


#: Chord error [m] an exported cylinder's or sphere's facets are made for (see world_mesh).
EXPORT_CHORD_ERROR = 1e-5


def world_mesh(solid: Solid, chord_error: float = EXPORT_CHORD_ERROR) -> trimesh.Trimesh:
    """The solid's surface as a world-frame triangle mesh [m] (what ``object.obj`` holds).

    Boxes and meshes are exact. Curved primitives are inscribed: a cylinder's facets lie
    within ``chord_error`` [m] of its surface; a sphere's icosphere level is chosen for
    ``chord_error`` on an average facet, and its largest facets sink about twice as deep
    (0.017 mm at 60 mm radius for the default), under the soundness tolerance of 0.05 mm.
    """
    shape = solid.shape
    if isinstance(shape, Cylinder):
        step = 2.0 * np.arccos(max(1.0 - chord_error / shape.radius, -1.0))
        sections = max(int(np.ceil(2 * np.pi / step)), 8)
        tm = trimesh.creation.cylinder(radius=shape.radius, height=shape.height, sections=sections)
    elif isinstance(shape, Sphere):
        # an icosphere's facets halve their angle with each subdivision (about 63 deg at 0)
        angle = 2.0 * np.arccos(max(1.0 - chord_error / shape.radius, -1.0))
        levels = int(np.ceil(np.log2(np.deg2rad(63.5) / angle))) if angle < np.deg2rad(63.5) else 0
        tm = trimesh.creation.icosphere(subdivisions=min(levels, 7), radius=shape.radius)
    else:
        tm = shape.to_trimesh()
    tm.apply_transform(solid.pose)
    return tm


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


def surface_samples(solid: Solid, count: int = 20000, seed: int = 0) -> NDArray[np.float64]:
    """Area-uniform world points on the solid's surface (deterministic for a seed)."""
    tm: trimesh.Trimesh = solid.shape.to_trimesh()
    pts, _ = trimesh.sample.sample_surface(tm, count, seed=seed)
    return transform_points(solid.pose, np.asarray(pts))
