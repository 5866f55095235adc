"""The Panda's rigid collision geometry as project shapes (for planners).

example-robot-data ships ``panda_collision.urdf`` whose collision elements are
spheres and cylinders wrapped around the arm's meshes; Pinocchio reads them
(:mod:`robots.collision_model`) and they are turned here into :mod:`robots.shapes`
so a planner checks the same vocabulary as the sweeper. The gripper's bodies
are dropped (the finger replaces it).
"""

from __future__ import annotations

import functools
from pathlib import Path
from typing import Any

import coal
import numpy as np
from numpy.typing import NDArray

from robots.collision_model import CollisionObject, collision_model
from robots.exceptions import RobotsError
from robots.shapes import Box, Cylinder, Shape, Sphere
from robots.urdf import ARM_LINKS, panda_source_urdf


def _shape(obj: CollisionObject, path: Path) -> Shape:
    """The project shape of a coal primitive (URDF sphere, cylinder or box)."""
    g: Any = obj.geometry
    if isinstance(g, coal.Sphere):
        return Sphere(float(g.radius))
    if isinstance(g, coal.Cylinder):
        return Cylinder(float(g.radius), 2.0 * float(g.halfLength))
    if isinstance(g, coal.Box):
        sx, sy, sz = (2.0 * float(v) for v in g.halfSide)
        return Box((sx, sy, sz))
    raise RobotsError(
        f"{path}: unsupported collision geometry {type(g).__name__} in link {obj.link}"
    )


@functools.cache
def panda_collision_bodies() -> tuple[tuple[str, Shape, NDArray[np.float64]], ...]:
    """``(link, shape, pose in link frame)`` for each collision primitive of the arm.

    In the URDF's order (base first, a link's elements as written); poses are read-only.
    """
    path = panda_source_urdf().with_name("panda_collision.urdf")
    _, objects = collision_model(path)
    out: list[tuple[str, Shape, NDArray[np.float64]]] = []
    for obj in objects:
        if obj.link not in ARM_LINKS:
            continue
        pose = np.array(obj.placement.homogeneous, dtype=np.float64)
        pose.setflags(write=False)
        out.append((obj.link, _shape(obj, path), pose))
    return tuple(out)


#: Links covered from the simulator's own collision mesh rather than from
#: ``panda_collision.urdf``: its capsule for ``panda_link7`` (radius 70 mm) reaches
#: 43 mm past the flange, along the finger, where the link's mesh ends at the flange.
MESH_COVERED_LINKS = ("panda_link7",)
#: Edge [m] of the blocks the mesh's hull is cut into, one ball around each piece.
MESH_COVER_BLOCK = 0.03


def ball_cover(points: NDArray[np.float64], block: float = MESH_COVER_BLOCK
               ) -> list[tuple[NDArray[np.float64], float]]:
    """Balls ``(centre, radius)`` [m] whose union contains the convex hull of ``points``.

    The hull is cut by a grid of ``block`` cubes; each piece is convex, so the ball
    about its bounding box's centre that holds its vertices holds all of it.
    """
    import manifold3d as mf

    hull = mf.Manifold.hull_points(np.asarray(points, dtype=np.float64))
    lo, hi = (np.asarray(b, dtype=np.float64) for b in np.split(np.asarray(hull.bounding_box()), 2))
    n = np.maximum(1, np.ceil((hi - lo) / block - 1e-9)).astype(int)
    out = []
    for ijk in np.ndindex(*n):
        corner = lo + block * np.asarray(ijk)
        piece = hull ^ mf.Manifold.cube([block] * 3).translate(corner.tolist())
        if piece.is_empty() or piece.volume() <= 0.0:
            continue
        v = np.asarray(piece.to_mesh64().vert_properties, dtype=np.float64)[:, :3]
        centre = 0.5 * (v.min(axis=0) + v.max(axis=0))
        out.append((centre, float(np.linalg.norm(v - centre, axis=1).max()) + 1e-6))
    return out


@functools.cache
def mesh_cover_bodies(link: str) -> tuple[tuple[str, Shape, NDArray[np.float64]], ...]:
    """``(link, Sphere, pose in link frame)`` balls covering ``link``'s collision mesh.

    The mesh is the one the simulator collides (``panda.urdf``'s, at its collision
    origin); the balls hold its convex hull (:func:`ball_cover`).
    """
    import xml.etree.ElementTree as ET

    import trimesh

    from robots.urdf import resolve_uri

    source = panda_source_urdf()
    node = next((el for el in ET.parse(source).getroot().iter("link")
                 if el.get("name") == link), None)
    col = None if node is None else node.find("collision")
    mesh = None if col is None else col.find("geometry/mesh")
    if col is None or mesh is None:
        raise RobotsError(f"{source}: link {link} has no collision mesh")
    origin = col.find("origin")
    if origin is not None and any(float(v) != 0.0 for key in ("xyz", "rpy")
                                  for v in origin.get(key, "0 0 0").split()):
        raise RobotsError(f"{source}: link {link}'s collision mesh has an origin; not supported")
    tm = trimesh.load(resolve_uri(mesh.get("filename", ""), source), force="mesh")
    out = []
    for centre, radius in ball_cover(np.asarray(tm.vertices)):  # type: ignore[attr-defined]
        pose = np.eye(4)
        pose[:3, 3] = centre
        pose.setflags(write=False)
        out.append((link, Sphere(radius), pose))
    return tuple(out)
