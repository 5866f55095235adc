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
