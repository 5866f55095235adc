"""The Panda URDFs read as text (ElementTree, trimesh's Euler matrices): the tests' reference.

Nothing here uses Pinocchio or the code under test, so the tests of :mod:`robots.hand` and
:mod:`robots.arm_geometry` compare what Pinocchio reads with the file itself.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import example_robot_data
import numpy as np
import trimesh.transformations as tf

PANDA = "panda_description/urdf/panda.urdf"


def panda_urdf(name: str = "panda.urdf") -> Path:
    """Path of one of example-robot-data's Panda URDFs."""
    return Path(example_robot_data.getModelPath(PANDA)) / PANDA.replace("panda.urdf", name)


def package_file(uri: str) -> Path:
    """A ``package://example-robot-data/...`` URI as a file of the installed package."""
    pkg, _, rel = uri.removeprefix("package://").partition("/")
    assert pkg == "example-robot-data", uri
    return Path(example_robot_data.getModelPath(PANDA)).parent / rel


def floats(text: str | None, default: str = "0 0 0") -> np.ndarray:
    """A URDF attribute's numbers (``default`` when it is missing)."""
    return np.array([float(v) for v in (text or default).split()])


def origin(element: ET.Element) -> np.ndarray:
    """The 4x4 pose of an element's ``<origin>`` (identity without one): R = Rz Ry Rx."""
    o = element.find("origin")
    xyz = floats(o.get("xyz") if o is not None else None)
    rpy = floats(o.get("rpy") if o is not None else None)
    T = tf.euler_matrix(*rpy, axes="sxyz")
    T[:3, 3] = xyz
    return T
