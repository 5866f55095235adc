"""The Franka Panda hand (parallel-jaw gripper) as a free-floating pybullet body.

The hand's geometry (boxes, TCP, opening) is :mod:`robots.hand`'s, read by
Pinocchio from example-robot-data's ``panda.urdf``. :func:`hand_urdf` writes that
URDF's hand links alone for pybullet; :class:`PandaHand` loads them into a
pybullet client, holds the hand with a fixed constraint that is moved like a
kinematic base, and drives the fingers with a force limit.
"""

from __future__ import annotations

import hashlib
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pybullet as pb
from numpy.typing import ArrayLike

from robots.hand import FINGER_JOINTS, FINGER_LINKS, HAND_LINK, MAX_OPENING
from robots.urdf import cache_dir, panda_source_urdf, resolve_uri


def hand_urdf() -> Path:
    """Path of a generated URDF holding only the Panda hand (palm + two fingers).

    Mesh URIs are made absolute; the palm's inertial frame is moved to the link
    frame so that pybullet's base frame is the hand frame.
    """
    src = panda_source_urdf()
    root = ET.parse(src).getroot()
    keep = {HAND_LINK, *FINGER_LINKS}
    robot = ET.Element("robot", {"name": "panda_hand"})
    for ln in root.findall("link"):
        if ln.get("name") in keep:
            for m in ln.iter("mesh"):
                m.set("filename", str(resolve_uri(str(m.get("filename")), src)))
            if ln.get("name") == HAND_LINK:
                inertial_origin = ln.find("inertial/origin")
                if inertial_origin is not None:
                    inertial_origin.set("xyz", "0 0 0")
            robot.append(ln)
    for j in root.findall("joint"):
        if j.get("name") in FINGER_JOINTS:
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
        self.fingers = tuple(names[n] for n in FINGER_JOINTS)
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
