"""The Franka Panda hand (parallel-jaw gripper) as boxes in its own frame, read by Pinocchio.

The hand links of example-robot-data's ``panda.urdf``: ``panda_hand`` (the palm,
whose collision mesh we bound by its box), ``panda_leftfinger`` and
``panda_rightfinger`` (four collision boxes each) on the prismatic joints
``panda_finger_joint1/2`` at z = 58.4 mm, opening along +y / -y by up to 40 mm
each. The hand frame is the URDF's: z is the approach direction (palm towards
fingertips), y the closing direction; the tool centre point (TCP, the centre
between the finger pads) is the frame ``panda_hand_tcp``, 103.4 mm along z.

Pinocchio gives the finger joints and the TCP relative to the arm's last joint;
bringing them into the hand frame leaves a rounding of about 1e-17 m against the
URDF's decimals. The pybullet body of the hand is :class:`sim.hand.PandaHand`.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Any

import coal
import numpy as np
from numpy.typing import ArrayLike, NDArray

from robots.collision_model import CollisionObject, collision_model, frame_placement, joint_id
from robots.urdf import UrdfError, panda_source_urdf

#: Largest jaw opening [m] (two fingers of 40 mm travel).
MAX_OPENING = 0.08
#: The palm's link; its frame is the hand frame.
HAND_LINK = "panda_hand"
#: The TCP's frame.
TCP_FRAME = "panda_hand_tcp"
#: The fingers' prismatic joints, left (opens along +y) then right (along -y).
FINGER_JOINTS = ("panda_finger_joint1", "panda_finger_joint2")
#: The fingers' links, in the order of :data:`FINGER_JOINTS`.
FINGER_LINKS = ("panda_leftfinger", "panda_rightfinger")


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


def _t3(v: ArrayLike) -> tuple[float, float, float]:
    a = np.asarray(v, dtype=np.float64).reshape(3)
    return (float(a[0]), float(a[1]), float(a[2]))


def _palm(objects: list[CollisionObject]) -> HandBox:
    """The box that bounds the palm's collision mesh (its vertices in the hand frame)."""
    if len(objects) != 1 or not isinstance(objects[0].geometry, coal.BVHModelBase):
        raise UrdfError(f"the Panda hand link {HAND_LINK} should have one collision mesh, got "
                        f"{[type(o.geometry).__name__ for o in objects]}")
    T = objects[0].placement
    v = np.asarray(objects[0].geometry.vertices(), dtype=np.float64) @ T.rotation.T + T.translation
    lo, hi = v.min(axis=0), v.max(axis=0)
    return HandBox("palm", _t3((lo + hi) / 2), _t3((hi - lo) / 2), 0)


def _side(model: Any, joint: int, to_hand: Any) -> int:
    """+1 or -1: the hand y direction a finger joint moves its finger in as it opens."""
    jm = model.joints[joint]
    jd = jm.createData()
    jm.calc(jd, np.zeros(jm.nq))
    axis = to_hand.rotation @ np.asarray(jd.S).reshape(6, -1)[:3, 0]  # linear part
    if not np.allclose(np.abs(axis), [0.0, 1.0, 0.0], atol=1e-9):
        raise UrdfError(f"finger joint {model.names[joint]} should slide along the hand's y "
                        f"axis, slides along {axis.tolist()}")
    return 1 if axis[1] > 0 else -1


def _fingers(model: Any, objects: list[CollisionObject], hand_joint: int, hand: Any
             ) -> tuple[list[HandBox], float]:
    """Each finger's boxes in the hand frame at opening 0, and the largest opening [m]."""
    boxes = []
    opening = 0.0
    for joint, link in zip(FINGER_JOINTS, FINGER_LINKS, strict=True):
        jid = joint_id(model, joint)
        if model.parents[jid] != hand_joint:
            raise UrdfError(f"finger joint {joint} does not hang on the hand {HAND_LINK}")
        in_hand = hand.inverse() * model.jointPlacements[jid]
        side = _side(model, jid, in_hand)
        opening += float(model.upperPositionLimit[model.idx_qs[jid]])
        cols = [o for o in objects if o.link == link]
        for i, obj in enumerate(cols):
            if not isinstance(obj.geometry, coal.Box):
                raise UrdfError(f"finger link {link} collision {i} should be a box, got "
                                f"{type(obj.geometry).__name__}")
            T = in_hand * obj.placement
            half = np.abs(T.rotation) @ np.asarray(obj.geometry.halfSide, dtype=np.float64)
            name = f"{'left' if side > 0 else 'right'}:{i}"
            # the rubber tip is the last box, the one farthest along z
            boxes.append(HandBox(name, _t3(T.translation), _t3(half), side, i == len(cols) - 1))
    return boxes, opening


@functools.cache
def panda_hand_geometry() -> PandaHandGeometry:
    """The hand's boxes, read by Pinocchio from example-robot-data's ``panda.urdf``.

    Raises:
        UrdfError: the URDF is unreadable or its hand is not shaped as described above.
    """
    model, objects = collision_model(panda_source_urdf())
    hand_joint, hand = frame_placement(model, HAND_LINK)
    tcp_joint, tcp = frame_placement(model, TCP_FRAME)
    tcp_in_hand = (hand.inverse() * tcp).translation
    if tcp_joint != hand_joint or np.any(np.abs(tcp_in_hand[:2]) > 1e-12):
        raise UrdfError(f"the TCP frame {TCP_FRAME} should lie on the hand's z axis, "
                        f"lies at {tcp_in_hand.tolist()} [m]")
    palm = _palm([o for o in objects if o.link == HAND_LINK])
    fingers, opening = _fingers(model, objects, hand_joint, hand)
    return PandaHandGeometry((palm, *fingers), float(tcp_in_hand[2]), opening)
