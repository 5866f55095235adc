"""A URDF's collision geometry as Pinocchio reads it, each object in its link's frame.

Pinocchio parses the URDF (links, joints, frames; ``package://`` URIs resolved under
:func:`robots.urdf.package_root`) and builds one coal collision object per ``<collision>``
element, in the file's order within each link, links in kinematic-tree order. Pinocchio
places an object relative to its parent *joint*; :class:`CollisionObject` gives it relative to
its *link*, the frame the URDF wrote it in.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import coal
import pinocchio as pin

from robots.urdf import UrdfError, package_root


@dataclass(frozen=True)
class CollisionObject:
    """One ``<collision>`` element of a URDF.

    Attributes:
        link: name of the link that holds it.
        geometry: the coal shape (``coal.Sphere``, ``coal.Cylinder``, ``coal.Box``, a
            ``coal.BVHModel*`` for a mesh, ...), in its own frame.
        placement: pose of the shape's frame in the link frame (``pin.SE3``, [m]).
        mesh_path: resolved mesh file for a mesh, else ``""``.
    """

    link: str
    geometry: Any
    placement: Any
    mesh_path: str


def collision_model(path: Path) -> tuple[Any, list[CollisionObject]]:
    """The Pinocchio model of the URDF at ``path`` and its collision objects, in order.

    A fresh model each call (callers cache what they derive from it).

    Raises:
        UrdfError: Pinocchio cannot read the file or one of its meshes.
    """
    try:
        model = pin.buildModelFromUrdf(str(path))
        geometry = pin.buildGeomFromUrdf(model, str(path), pin.GeometryType.COLLISION,
                                         package_dirs=[str(package_root(path))])
    except (RuntimeError, ValueError, OSError) as exc:
        raise UrdfError(f"Pinocchio cannot read the robot description {path}: {exc}") from exc
    objects = []
    for obj in geometry.geometryObjects:
        frame = model.frames[obj.parentFrame]
        mesh = obj.meshPath if isinstance(obj.geometry, coal.BVHModelBase) else ""
        objects.append(CollisionObject(frame.name, obj.geometry,
                                       frame.placement.inverse() * obj.placement, mesh))
    return model, objects


def frame_placement(model: Any, name: str) -> tuple[int, Any]:
    """Parent joint id and placement (``pin.SE3``, [m]) in that joint's frame of a frame.

    Raises:
        UrdfError: the model has no frame of that name.
    """
    if not model.existFrame(name):
        raise UrdfError(f"the robot model has no frame {name!r}; frames: "
                        f"{sorted({f.name for f in model.frames})}")
    frame = model.frames[model.getFrameId(name)]
    return int(frame.parentJoint), frame.placement


def joint_id(model: Any, name: str) -> int:
    """Index of a joint of the model.

    Raises:
        UrdfError: the model has no joint of that name.
    """
    if not model.existJointName(name):
        raise UrdfError(f"the robot model has no joint {name!r}; joints: {list(model.names)}")
    return int(model.getJointId(name))
