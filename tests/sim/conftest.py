import numpy as np
import pytest
import trimesh

from robots.kinematics import FingerArmKinematics
from robots.shapes import l_block
from tests.object_files import CUBE_URDF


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
    urdf.write_text(CUBE_URDF)
    garbage = tmp_path / "garbage.obj"
    garbage.write_text("this is not a mesh\n")
    bad_urdf = tmp_path / "bad.urdf"
    bad_urdf.write_text("<robot name='x'><link name='a'>")
    return {"obj": obj, "stl": stl, "urdf": urdf, "garbage": garbage, "bad_urdf": bad_urdf}


def rng(seed):
    return np.random.default_rng(seed)
