"""The Panda's rigid collision geometry as project shapes (for planners).

example-robot-data ships ``panda_collision.urdf`` whose collision elements are
spheres and cylinders wrapped around the arm's meshes; they are read here into
:mod:`robots.shapes` so a planner checks the same vocabulary as the sweeper.
The gripper's bodies are dropped (the finger replaces it).
"""

from __future__ import annotations

import functools
import xml.etree.ElementTree as ET

import numpy as np
from numpy.typing import NDArray

from robots.exceptions import RobotsError
from robots.poses import make_pose
from robots.shapes import Box, Cylinder, Shape, Sphere
from robots.urdf import ARM_LINKS, panda_source_urdf


def _rotation_rpy(r: float, p: float, y: float) -> NDArray[np.float64]:
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    Rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    Ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    Rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return Rz @ Ry @ Rx


@functools.cache
def panda_collision_bodies() -> tuple[tuple[str, Shape, NDArray[np.float64]], ...]:
    """``(link, shape, pose in link frame)`` for each collision primitive of the arm."""
    path = panda_source_urdf().with_name("panda_collision.urdf")
    try:
        root = ET.parse(path).getroot()
    except (OSError, ET.ParseError) as exc:
        raise RobotsError(f"cannot read the Panda collision model {path}: {exc}") from exc
    out: list[tuple[str, Shape, NDArray[np.float64]]] = []
    for link in root.iter("link"):
        name = link.get("name", "")
        if name not in ARM_LINKS:
            continue
        for col in link.iter("collision"):
            origin = col.find("origin")
            xyz = [float(v) for v in (origin.get("xyz", "0 0 0") if origin is not None
                                      else "0 0 0").split()]
            rpy = [float(v) for v in (origin.get("rpy", "0 0 0") if origin is not None
                                      else "0 0 0").split()]
            geom = col.find("geometry")
            shape: Shape | None = None
            if geom is not None:
                if (el := geom.find("sphere")) is not None:
                    shape = Sphere(float(el.get("radius", "0")))
                elif (el := geom.find("cylinder")) is not None:
                    shape = Cylinder(float(el.get("radius", "0")), float(el.get("length", "0")))
                elif (el := geom.find("box")) is not None:
                    sx, sy, sz = (float(v) for v in el.get("size", "0 0 0").split())
                    shape = Box((sx, sy, sz))
            if shape is None:
                raise RobotsError(f"{path}: unsupported collision geometry in link {name}")
            pose = make_pose(_rotation_rpy(*rpy), xyz)
            pose.setflags(write=False)
            out.append((name, shape, pose))
    return tuple(out)
