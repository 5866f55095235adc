"""The Franka Panda hand (parallel-jaw gripper), as geometry and as a free-floating pybullet body.

Both read the hand links of example-robot-data's ``panda.urdf``: ``panda_hand``
(the palm, whose collision mesh we bound by its box), ``panda_leftfinger`` and
``panda_rightfinger`` (four collision boxes each) on the prismatic joints
``panda_finger_joint1/2`` at z = 58.4 mm, opening along +y / -y by up to 40 mm
each. The hand frame is the URDF's: z is the approach direction (palm towards
fingertips), y the closing direction; the tool centre point (TCP, the centre
between the finger pads) is 103.4 mm along z.

:class:`PandaHandGeometry` gives the hand as axis-aligned boxes in the hand
frame for a jaw opening (for free-space checks); :class:`PandaHand` loads the
hand alone into a pybullet client, holds it with a fixed constraint that is
moved like a kinematic base, and drives the fingers with a force limit.
"""

from __future__ import annotations

import functools
import hashlib
import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pybullet as pb
from numpy.typing import ArrayLike, NDArray

from robots.urdf import cache_dir, panda_source_urdf

#: Largest jaw opening [m] (two fingers of 40 mm travel).
MAX_OPENING = 0.08
_FINGER_JOINTS = ("panda_finger_joint1", "panda_finger_joint2")
_FINGER_LINKS = ("panda_leftfinger", "panda_rightfinger")
_HAND_LINK = "panda_hand"
_TCP_JOINT = "panda_hand_tcp_joint"


@dataclass(frozen=True)
class HandBox:
    """One axis-aligned box of the hand, in the hand frame.

    Attributes:
        name: which part (``palm``, ``left:<i>``, ``right:<i>``).
        center: box centre [m] in the hand frame with the jaws closed (opening 0).
        half: half extents [m] along the hand's x, y, z.
        side: 0 for the palm, +1 for the left finger (moves along +y as the jaws
            open), -1 for the right finger (moves along -y).
        pad: True for a finger's rubber tip, the part that grips.
    """

    name: str
    center: tuple[float, float, float]
    half: tuple[float, float, float]
    side: int
    pad: bool = False

    def at(self, opening: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Centre and half extents [m] with the jaws open by ``opening`` [m]."""
        c = np.array(self.center)
        c[1] += self.side * opening / 2.0
        return c, np.array(self.half)


@dataclass(frozen=True)
class PandaHandGeometry:
    """The Panda hand as boxes in its own frame (from the URDF).

    Attributes:
        boxes: the palm's box and each finger's collision boxes (a rotated box
            is replaced by its axis-aligned bounds in the hand frame: larger, never
            smaller).
        tcp: distance [m] along z from the hand frame to the TCP.
        max_opening: largest jaw opening [m].
    """

    boxes: tuple[HandBox, ...]
    tcp: float
    max_opening: float = MAX_OPENING

    def parts(self, opening: float) -> list[tuple[HandBox, NDArray, NDArray]]:
        """Every box with its centre and half extents [m] in the hand frame at ``opening`` [m]."""
        return [(b, *b.at(opening)) for b in self.boxes]

    @property
    def pad_half(self) -> NDArray[np.float64]:
        """Half extents [m] of a finger pad (the rubber tip)."""
        return np.array(next(b.half for b in self.boxes if b.pad))

    @property
    def pad_center_z(self) -> float:
        """Height [m] of the pads' centre along the hand z axis."""
        return float(next(b.center[2] for b in self.boxes if b.pad))


def _floats(text: str | None, n: int = 3) -> NDArray[np.float64]:
    if not text:
        return np.zeros(n)
    return np.array([float(v) for v in text.split()])


def _t3(v: ArrayLike) -> tuple[float, float, float]:
    a = np.asarray(v, dtype=np.float64).reshape(3)
    return (float(a[0]), float(a[1]), float(a[2]))


def _rpy_matrix(rpy: NDArray[np.float64]) -> NDArray[np.float64]:
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = (math.cos(r), math.sin(r), math.cos(p), math.sin(p),
                              math.cos(y), math.sin(y))
    return np.array([
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ])


@functools.cache
def panda_hand_geometry() -> PandaHandGeometry:
    """The hand's boxes, read from example-robot-data's ``panda.urdf`` and its hand mesh."""
    import trimesh

    src = panda_source_urdf()
    root = ET.parse(src).getroot()
    links = {ln.get("name"): ln for ln in root.findall("link")}
    joints = {j.get("name"): j for j in root.findall("joint")}
    mesh_el = links[_HAND_LINK].find("collision/geometry/mesh")
    assert mesh_el is not None
    mesh_path = _resolve(str(mesh_el.get("filename")), src)
    lo, hi = trimesh.load(mesh_path, force="mesh").bounds
    boxes = [HandBox("palm", _t3((lo + hi) / 2), _t3((hi - lo) / 2), 0)]
    for joint, link, side in zip(_FINGER_JOINTS, _FINGER_LINKS, (1, -1), strict=True):
        origin = joints[joint].find("origin")
        assert origin is not None
        j_xyz = _floats(origin.get("xyz"))
        cols = links[link].findall("collision")
        for i, col in enumerate(cols):
            o = col.find("origin")
            xyz = _floats(o.get("xyz") if o is not None else None)
            rpy = _floats(o.get("rpy") if o is not None else None)
            box = col.find("geometry/box")
            assert box is not None
            half = _floats(box.get("size")) / 2.0
            half_aabb = np.abs(_rpy_matrix(rpy)) @ half
            name = f"{'left' if side > 0 else 'right'}:{i}"
            # the rubber tip is the last box, the one farthest along z
            pad = i == len(cols) - 1
            boxes.append(HandBox(name, _t3(j_xyz + xyz), _t3(half_aabb), side, pad))
    tcp_el = joints[_TCP_JOINT].find("origin")
    assert tcp_el is not None
    return PandaHandGeometry(tuple(boxes), float(_floats(tcp_el.get("xyz"))[2]))


def _resolve(uri: str, source: Path) -> Path:
    """Absolute path of a ``package://example-robot-data/...`` (or relative) mesh URI."""
    if uri.startswith("package://"):
        pkg, _, rel = uri[len("package://"):].partition("/")
        robots_dir = source.parents[2]
        return robots_dir.parent / rel if pkg == robots_dir.parent.name else \
            robots_dir.parent.parent / pkg / rel
    return (source.parent / uri).resolve()


def hand_urdf() -> Path:
    """Path of a generated URDF holding only the Panda hand (palm + two fingers).

    Mesh URIs are made absolute; the palm's inertial frame is moved to the link
    frame so that pybullet's base frame is the hand frame.
    """
    src = panda_source_urdf()
    root = ET.parse(src).getroot()
    keep = {_HAND_LINK, *_FINGER_LINKS}
    robot = ET.Element("robot", {"name": "panda_hand"})
    for ln in root.findall("link"):
        if ln.get("name") in keep:
            for m in ln.iter("mesh"):
                m.set("filename", str(_resolve(str(m.get("filename")), src)))
            if ln.get("name") == _HAND_LINK:
                inertial_origin = ln.find("inertial/origin")
                if inertial_origin is not None:
                    inertial_origin.set("xyz", "0 0 0")
            robot.append(ln)
    for j in root.findall("joint"):
        if j.get("name") in _FINGER_JOINTS:
            mimic = j.find("mimic")
            if mimic is not None:
                j.remove(mimic)  # both fingers are driven explicitly
            robot.append(j)
    text = ET.tostring(robot, encoding="unicode")
    digest = hashlib.sha256(text.encode()).hexdigest()[:16]
    path = cache_dir() / f"panda_hand_{digest}.urdf"
    if not path.is_file():
        tmp = path.with_suffix(f".{digest}.tmp")
        tmp.write_text(text)
        tmp.replace(path)
    return path


class PandaHand:
    """A free-floating Panda hand in a pybullet client, moved by a fixed constraint.

    Args:
        client: pybullet physics client id.
        position: initial hand-frame origin [m] (world).
        quaternion_xyzw: initial hand orientation.
        opening: initial jaw opening [m].
        friction: lateral friction of the finger pads.
        max_force: force [N] the constraint may exert to hold the hand on its path.
    """

    def __init__(
        self,
        client: int,
        position: ArrayLike,
        quaternion_xyzw: ArrayLike,
        opening: float = MAX_OPENING,
        friction: float = 1.0,
        max_force: float = 500.0,
    ) -> None:
        self.client = client
        self.max_force = max_force
        pos = [float(v) for v in np.asarray(position).reshape(3)]
        quat = [float(v) for v in np.asarray(quaternion_xyzw).reshape(4)]
        self.body = pb.loadURDF(str(hand_urdf()), pos, quat, useFixedBase=False,
                                flags=pb.URDF_USE_INERTIA_FROM_FILE, physicsClientId=client)
        names = {
            pb.getJointInfo(self.body, i, physicsClientId=client)[1].decode(): i
            for i in range(pb.getNumJoints(self.body, physicsClientId=client))
        }
        self.fingers = tuple(names[n] for n in _FINGER_JOINTS)
        for link in (-1, *self.fingers):
            pb.changeDynamics(self.body, link, lateralFriction=friction, spinningFriction=0.002,
                              physicsClientId=client)
        q = float(np.clip(opening / 2.0, 0.0, MAX_OPENING / 2.0))
        for j in self.fingers:
            pb.resetJointState(self.body, j, q, physicsClientId=client)
        self.constraint = pb.createConstraint(
            self.body, -1, -1, -1, pb.JOINT_FIXED, [0, 0, 0], [0, 0, 0], pos,
            childFrameOrientation=quat, physicsClientId=client,
        )
        self.move_to(pos, quat)
        self.command_opening(opening, force=40.0)

    def move_to(self, position: ArrayLike, quaternion_xyzw: ArrayLike) -> None:
        """Set the constraint's target: the hand frame's world pose [m]."""
        pb.changeConstraint(
            self.constraint,
            [float(v) for v in np.asarray(position).reshape(3)],
            jointChildFrameOrientation=[float(v) for v in np.asarray(quaternion_xyzw).reshape(4)],
            maxForce=self.max_force,
            physicsClientId=self.client,
        )

    def command_opening(self, opening: float, force: float, speed: float = 0.1) -> None:
        """Drive both fingers towards a jaw opening [m] with at most ``force`` [N] each.

        ``speed`` is each finger's largest velocity [m/s].
        """
        q = float(np.clip(opening / 2.0, 0.0, MAX_OPENING / 2.0))
        for j in self.fingers:
            pb.setJointMotorControl2(self.body, j, pb.POSITION_CONTROL, targetPosition=q,
                                     force=force, maxVelocity=speed, physicsClientId=self.client)

    def opening(self) -> float:
        """Current jaw opening [m] (sum of the two finger travels)."""
        return float(sum(pb.getJointState(self.body, j, physicsClientId=self.client)[0]
                         for j in self.fingers))

    def touching(self, body: int) -> tuple[bool, bool]:
        """Whether the left and the right finger touch ``body``."""
        return tuple(  # type: ignore[return-value]
            bool(pb.getContactPoints(self.body, body, linkIndexA=j, physicsClientId=self.client))
            for j in self.fingers
        )
