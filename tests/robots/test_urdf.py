import xml.etree.ElementTree as ET

import pinocchio as pin
import pybullet as pb

from robots.finger import FingerSpec
from robots.urdf import ARM_JOINTS, panda_finger_urdf


def test_generated_urdf_has_finger_and_no_gripper(tmp_path):
    path = panda_finger_urdf(directory=tmp_path)
    root = ET.parse(path).getroot()
    links = {link.get("name") for link in root.iter("link")}
    assert {FingerSpec.PROXIMAL, FingerSpec.DISTAL} <= links
    assert not links & {"panda_hand", "panda_leftfinger", "panda_rightfinger"}
    for mesh in root.iter("mesh"):
        assert "package://" not in mesh.get("filename")


def test_generation_is_cached_and_keyed_by_spec(tmp_path):
    a = panda_finger_urdf(directory=tmp_path)
    assert panda_finger_urdf(directory=tmp_path) == a
    b = panda_finger_urdf(FingerSpec(stiffness=0.2), directory=tmp_path)
    assert a != b


def test_pinocchio_and_pybullet_load_the_same_file(tmp_path):
    path = panda_finger_urdf(directory=tmp_path)
    model = pin.buildModelFromUrdf(str(path))
    assert list(model.names)[1:] == [*ARM_JOINTS, *FingerSpec.JOINTS]
    client = pb.connect(pb.DIRECT)
    try:
        body = pb.loadURDF(str(path), useFixedBase=True, physicsClientId=client)
        movable = [
            pb.getJointInfo(body, i, physicsClientId=client)[1].decode()
            for i in range(pb.getNumJoints(body, physicsClientId=client))
            if pb.getJointInfo(body, i, physicsClientId=client)[2] == pb.JOINT_REVOLUTE
        ]
        assert movable == [*ARM_JOINTS, *FingerSpec.JOINTS]
    finally:
        pb.disconnect(client)
