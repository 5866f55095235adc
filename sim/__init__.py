"""Pybullet simulation of the finger on the Panda: world, objects, sensors, control."""

from sim.control import JointPath, PathFollower
from sim.exceptions import CommandError, ObjectPlacementError, ObjectSpecError, SimError
from sim.noise import NOISE_PRESETS, NoiseModel, worst_case_link_error
from sim.objects import KINDS, PlacedObject, build_shape
from sim.observation import Observation
from sim.world import (
    CONTACT_PENETRATION_TOLERANCE,
    RigidCollision,
    World,
    WorldOptions,
)

__all__ = [
    "CONTACT_PENETRATION_TOLERANCE",
    "KINDS",
    "NOISE_PRESETS",
    "CommandError",
    "JointPath",
    "NoiseModel",
    "ObjectPlacementError",
    "ObjectSpecError",
    "Observation",
    "PathFollower",
    "PlacedObject",
    "RigidCollision",
    "SimError",
    "World",
    "WorldOptions",
    "build_shape",
    "worst_case_link_error",
]
