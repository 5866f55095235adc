"""Pinocchio's reading of a URDF's collision geometry, in link frames, with our one resolver."""

from __future__ import annotations

import numpy as np
import pytest

from robots.collision_model import collision_model, frame_placement, joint_id
from robots.urdf import UrdfError, package_root, resolve_uri
from tests.robots.urdf_text import package_file, panda_urdf


def test_pinocchio_resolves_meshes_as_resolve_uri_does():
    src = panda_urdf()
    _, objects = collision_model(src)
    hand = [o for o in objects if o.link == "panda_hand"]
    assert len(hand) == 1
    uri = "package://example-robot-data/robots/panda_description/meshes/collision/hand.stl"
    assert hand[0].mesh_path == str(resolve_uri(uri, src)) == str(package_root(src) /
                                                                 uri.removeprefix("package://"))
    assert resolve_uri(uri, src).resolve() == package_file(uri).resolve()
    assert all(o.mesh_path == "" for o in objects if o.link == "panda_leftfinger")


def test_placements_are_in_the_link_frame():
    # panda_link8 and the hand hang on fixed joints: Pinocchio places their objects relative
    # to panda_joint7, but the link frame is what the URDF wrote
    _, objects = collision_model(panda_urdf("panda_collision.urdf"))
    hand = [o for o in objects if o.link == "panda_hand"]
    assert len(hand) == 3
    want = np.eye(4)
    want[:3, 3] = [0.0, -0.075, 0.03]  # the second element: a sphere without rotation
    np.testing.assert_allclose(hand[1].placement.homogeneous, want, rtol=0, atol=1e-15)


def test_unknown_names_and_unreadable_files_are_urdf_errors(tmp_path):
    model, _ = collision_model(panda_urdf())
    with pytest.raises(UrdfError, match="no frame 'nope'"):
        frame_placement(model, "nope")
    with pytest.raises(UrdfError, match="no joint 'nope'"):
        joint_id(model, "nope")
    parent, placement = frame_placement(model, "panda_hand_tcp")
    assert model.names[parent] == "panda_joint7"
    assert placement.translation[2] == pytest.approx(0.107 + 0.1034, abs=1e-12)
    bad = tmp_path / "a" / "b" / "c" / "d" / "bad.urdf"
    bad.parent.mkdir(parents=True)
    bad.write_text("<robot name='x'><link name='a'>")
    with pytest.raises(UrdfError, match="cannot read"):
        collision_model(bad)


def test_resolve_uri_resolves_relative_paths_and_rejects_missing_files():
    src = panda_urdf()
    rel = resolve_uri("../meshes/collision/hand.stl", src)
    assert rel.is_file() and rel.is_absolute()
    with pytest.raises(UrdfError, match="does not resolve"):
        resolve_uri("package://example-robot-data/robots/nope.stl", src)
