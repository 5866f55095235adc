"""Finger and arm description: shapes, one generated URDF, Pinocchio kinematics."""

from robots.exceptions import InvalidPoseError, InvalidShapeError, KinematicsError, RobotsError
from robots.finger import FingerSpec, FingerSpecError, deflection_angle
from robots.kinematics import FingerArmKinematics, IkOptions, IkResult, RigidBody
from robots.shapes import Box, Capsule, Cylinder, Mesh, Shape, Sphere, l_block, u_channel
from robots.urdf import UrdfError, panda_finger_urdf

__all__ = [
    "Box",
    "Capsule",
    "Cylinder",
    "FingerArmKinematics",
    "FingerSpec",
    "FingerSpecError",
    "IkOptions",
    "IkResult",
    "InvalidPoseError",
    "InvalidShapeError",
    "KinematicsError",
    "Mesh",
    "RigidBody",
    "RobotsError",
    "Shape",
    "Sphere",
    "UrdfError",
    "deflection_angle",
    "l_block",
    "panda_finger_urdf",
    "u_channel",
]
