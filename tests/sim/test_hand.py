"""The pybullet Panda hand: its generated URDF, and a body whose fingers open as commanded."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import pybullet as pb
import pytest

from robots.hand import FINGER_JOINTS, FINGER_LINKS, HAND_LINK, MAX_OPENING
from sim.hand import PandaHand, hand_urdf


def test_hand_urdf_holds_the_hand_alone_with_absolute_meshes():
    path = hand_urdf()
    assert hand_urdf() == path  # cached by content
    root = ET.parse(path).getroot()
    assert {ln.get("name") for ln in root.iter("link")} == {HAND_LINK, *FINGER_LINKS}
    assert [j.get("name") for j in root.iter("joint")] == list(FINGER_JOINTS)
    assert root.find("joint/mimic") is None
    meshes = [Path(str(m.get("filename"))) for m in root.iter("mesh")]
    assert meshes and all(m.is_absolute() and m.is_file() for m in meshes)


def test_fingers_open_to_the_commanded_width():
    cid = pb.connect(pb.DIRECT)
    try:
        hand = PandaHand(cid, [0.0, 0.0, 0.5], [0.0, 0.0, 0.0, 1.0], opening=0.05)
        assert hand.opening() == pytest.approx(0.05, abs=1e-9)
        hand.command_opening(2 * MAX_OPENING, force=20.0)  # clipped to the largest opening
        for _ in range(480):
            pb.stepSimulation(physicsClientId=cid)
        assert hand.opening() == pytest.approx(MAX_OPENING, abs=1e-3)
    finally:
        pb.disconnect(physicsClientId=cid)
