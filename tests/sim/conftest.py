import numpy as np
import pytest
import trimesh

from robots.kinematics import FingerArmKinematics
from robots.shapes import l_block


@pytest.fixture(scope="session")
def kin():
    return FingerArmKinematics()


@pytest.fixture
def mesh_files(tmp_path):
    """Write a concave .obj, a convex .stl, a valid .urdf and some broken files."""
    obj = tmp_path / "l.obj"
    l_block().to_trimesh().export(obj)
    stl = tmp_path / "box.stl"
    trimesh.creation.box(extents=(0.04, 0.04, 0.04)).export(stl)
    urdf = tmp_path / "thing.urdf"
    urdf.write_text(
        '<robot name="thing"><link name="base"><collision><geometry>'
        '<box size="0.05 0.05 0.05"/></geometry></collision>'
        '<inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/>'
        "</inertial></link></robot>"
    )
    garbage = tmp_path / "garbage.obj"
    garbage.write_text("this is not a mesh\n")
    bad_urdf = tmp_path / "bad.urdf"
    bad_urdf.write_text("<robot name='x'><link name='a'>")
    return {"obj": obj, "stl": stl, "urdf": urdf, "garbage": garbage, "bad_urdf": bad_urdf}


def rng(seed):
    return np.random.default_rng(seed)
