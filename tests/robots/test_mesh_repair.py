"""Mesh files that are not closed solids: repaired where they can be, refused where not."""

import numpy as np
import pytest
import trimesh

from robots.exceptions import InvalidShapeError
from robots.shapes import Mesh


def _box(size, centre=(0.0, 0.0, 0.0)):
    b = trimesh.creation.box(extents=size)
    b.apply_translation(centre)
    return b


def holed_box(path):
    """A 50 x 40 x 60 mm box with its -x face missing (a scan that did not close)."""
    b = _box((0.05, 0.04, 0.06))
    trimesh.Trimesh(b.vertices, b.faces[b.face_normals[:, 0] > -0.9], process=False).export(path)
    return 0.05 * 0.04 * 0.06


def edge_sharing_boxes(path):
    """Two 40 x 40 x 90 mm posts sharing one vertical edge: non-manifold once vertices merge."""
    a = _box((0.04, 0.04, 0.09), (0.02, 0.02, 0.0))
    b = _box((0.04, 0.04, 0.09), (-0.02, -0.02, 0.0))
    trimesh.util.concatenate([a, b]).export(path)
    return 2 * 0.04 * 0.04 * 0.09


def walled_boxes(path):
    """Two 40 mm cubes side by side, each with its own face where they touch (a CAD assembly)."""
    a = _box((0.04, 0.04, 0.04), (0.02, 0.0, 0.0))
    b = _box((0.04, 0.04, 0.04), (-0.02, 0.0, 0.0))
    trimesh.util.concatenate([a, b]).export(path)
    return 2 * 0.04**3


def _check(mesh, volume):
    tm = mesh.to_trimesh()
    assert tm.is_watertight and tm.is_winding_consistent
    assert tm.volume == pytest.approx(volume, rel=1e-9)


def test_a_holed_mesh_is_closed_and_says_so(tmp_path):
    volume = holed_box(tmp_path / "holed.obj")
    mesh = Mesh.from_file(tmp_path / "holed.obj")
    _check(mesh, volume)
    assert mesh.repaired == "filled 1 hole"
    assert mesh.describe()["repaired"] == "filled 1 hole"
    assert mesh.signed_distance([[0.0, 0.0, 0.0]])[0] == pytest.approx(-0.02)  # inside


def test_boxes_sharing_an_edge_are_split_into_two_solids(tmp_path):
    volume = edge_sharing_boxes(tmp_path / "edge.obj")
    mesh = Mesh.from_file(tmp_path / "edge.obj")
    _check(mesh, volume)
    assert "non-manifold edge" in mesh.repaired
    d = mesh.signed_distance([[0.02, 0.02, 0.0], [-0.02, -0.02, 0.0], [0.02, -0.02, 0.0]])
    assert d[0] < 0 and d[1] < 0 and d[2] > 0


def test_an_inner_wall_is_removed_and_the_bodies_joined(tmp_path):
    volume = walled_boxes(tmp_path / "wall.obj")
    mesh = Mesh.from_file(tmp_path / "wall.obj")
    _check(mesh, volume)
    assert "union" in mesh.repaired
    assert mesh.signed_distance([[0.0, 0.0, 0.0]])[0] == pytest.approx(-0.02)  # no wall inside


def test_flipped_triangles_and_repeats_are_fixed(tmp_path):
    b = _box((0.05, 0.04, 0.06))
    f = np.vstack([b.faces, b.faces[:2]])
    f[2:5] = f[2:5, ::-1]
    trimesh.Trimesh(b.vertices, f, process=False).export(tmp_path / "f.obj")
    mesh = Mesh.from_file(tmp_path / "f.obj")
    _check(mesh, 0.05 * 0.04 * 0.06)
    assert mesh.repaired == "dropped 2 repeated triangles, turned 3 triangles outward"


def test_an_open_scan_bottom_of_any_shape_is_closed(tmp_path):
    s = trimesh.creation.icosphere(3, 0.03)
    keep = s.triangles_center[:, 2] > -0.012  # a ragged, many-edged hole
    trimesh.Trimesh(s.vertices, s.faces[keep]).export(tmp_path / "scan.stl")
    mesh = Mesh.from_file(tmp_path / "scan.stl")
    tm = mesh.to_trimesh()
    assert tm.is_watertight and 0.6 * s.volume < tm.volume < s.volume
    assert mesh.repaired.endswith("filled 1 hole")  # an STL's vertices merged, then reported


def test_a_closed_file_is_not_reported_as_repaired(tmp_path):
    _box((0.05, 0.04, 0.06)).export(tmp_path / "box.stl")  # an STL is a soup: merging is reading
    assert Mesh.from_file(tmp_path / "box.stl").repaired is None


def test_what_cannot_be_a_solid_is_refused_in_one_line(tmp_path):
    strip = trimesh.Trimesh(
        [[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0], [0, 2, 0], [1, 2, 0]],
        [[0, 1, 2], [1, 3, 2], [2, 3, 4], [3, 5, 4]],
    )
    strip.export(tmp_path / "strip.obj")
    with pytest.raises(InvalidShapeError, match="cannot be made a closed solid") as err:
        Mesh.from_file(tmp_path / "strip.obj")
    assert "\n" not in str(err.value)
