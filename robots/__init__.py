"""Finger and arm description: shapes, one generated URDF, Pinocchio kinematics."""

from robots.exceptions import InvalidPoseError, InvalidShapeError, KinematicsError, RobotsError
from robots.shapes import Box, Capsule, Cylinder, Mesh, Shape, Sphere, l_block, u_channel

__all__ = [
    "Box",
    "Capsule",
    "Cylinder",
    "InvalidPoseError",
    "InvalidShapeError",
    "KinematicsError",
    "Mesh",
    "RobotsError",
    "Shape",
    "Sphere",
    "l_block",
    "u_channel",
]
