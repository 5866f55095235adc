"""Exports: OctoMap files read back, meshes, point clouds, the free-space API."""

import fcl
import numpy as np
import octomap
import pytest

from explorer import cli
from explorer.io.export import FORMATS, bound_mesh, classify_with_octree, export_map, surface_mesh
from explorer.io.free_space import FreeSpace
from explorer.io.map_io import save_map
from explorer.map.voxel_map import Grid, State, VoxelMap
from explorer.sweeping.sweeper import Sweeper, SweeperOptions
from robots.poses import make_pose
from robots.shapes import Box


@pytest.fixture(scope="module")
def explored(tmp_path_factory):
    """A small map: a finger swept over a region and touching a block's corner."""
    vmap = VoxelMap.from_bounds([0.4707, -0.0203, 0.0], [0.5301, 0.0302, 0.05], 0.001)
    sw = Sweeper(vmap, {"d": Box((0.02, 0.02, 0.03))}, ["d"], SweeperOptions(margin=0.0))
    for x in np.arange(0.48, 0.52, 0.002):
        sw.update({"d": make_pose(None, [x, 0.0, 0.03])}, False, 0.0)
    sw.update({"d": make_pose(None, [0.521, 0.0, 0.03])}, True, 1.0)
    # pretend the finger localized part of the set: mark it Contact via the sweeper's API
    s = sw.sets[0]
    s_keys = s.voxels[:40]
    vmap.set_states(vmap.grid.unlinear(s_keys), State.CONTACT)
    path = tmp_path_factory.mktemp("map") / "map.npz"
    save_map(path, vmap, sw.sets)
    return vmap, sw, path


def test_grid_origin_snaps_to_the_resolution():
    g = Grid.from_bounds([0.4707, -0.0203, 0.0], [0.5301, 0.0302, 0.05], 0.001)
    assert np.allclose(np.asarray(g.origin) / 0.001, np.rint(np.asarray(g.origin) / 0.001))
    assert np.all(g.origin_array <= [0.4707, -0.0203, 0.0])
    assert np.all(g.upper >= [0.5301, 0.0302, 0.05])


def test_exported_bt_classifies_every_voxel_centre_as_the_map_does(explored, tmp_path):
    vmap, _, path = explored
    bt = export_map(path, "bt", tmp_path / "m.bt")
    tree = octomap.OcTree(vmap.resolution)
    assert tree.readBinary(str(bt).encode())
    g = vmap.grid
    ijk = np.argwhere(np.ones(g.shape, dtype=bool))
    got = classify_with_octree(tree, g.centers(ijk))
    states = vmap.states_at(ijk)
    expected = np.where(states == State.EMPTY, 1, 2)  # free / occupied
    assert np.array_equal(got, expected)
    assert {1, 2} <= set(np.unique(got).tolist())
    # outside the target volume: unknown
    outside = g.upper + 0.01
    assert classify_with_octree(tree, outside[None, :]).tolist() == [0]


def test_ot_file_is_a_full_octomap(explored, tmp_path):
    _, _, path = explored
    ot = export_map(path, "ot", tmp_path / "m.ot")
    assert ot.read_bytes().startswith(b"# Octomap OcTree file")


def test_meshes_bound_the_non_empty_region_and_the_contacts(explored, tmp_path):
    vmap, _, path = explored
    bound = bound_mesh(vmap)
    assert bound.is_watertight
    non_empty = int(np.count_nonzero(vmap.dense() != State.EMPTY))
    assert bound.volume == pytest.approx(non_empty * vmap.resolution**3, rel=1e-6)
    surf = surface_mesh(vmap)
    assert surf.volume == pytest.approx(40 * vmap.resolution**3, rel=1e-6)
    for fmt in ("bound.ply", "bound.obj", "surface.ply", "surface.obj"):
        assert export_map(path, fmt, tmp_path / f"x.{fmt}").stat().st_size > 0


def test_point_cloud_has_one_point_per_contact_voxel(explored, tmp_path):
    _, _, path = explored
    text = export_map(path, "points.ply", tmp_path / "p.ply").read_text()
    header, body = text.split("end_header\n")
    assert "element vertex 40" in header and "property float nx" in header
    assert len(body.strip().splitlines()) == 40


def test_free_space_api_reads_the_same_map(explored):
    vmap, _, path = explored
    fs = FreeSpace.load(path)
    g = vmap.grid
    rng = np.random.default_rng(0)
    pts = rng.uniform(g.origin_array, g.upper, (2000, 3))
    free = fs.is_free(pts)
    assert np.array_equal(free, vmap.states_at_points(pts) == State.EMPTY)
    assert not fs.is_free(g.upper[None, :] + 0.001)[0]
    clear = fs.clearance(pts)
    assert np.all(clear[~free] == 0.0) and np.all(clear >= 0.0)
    # a lower bound: no obstacle voxel centre is closer than the clearance
    blocked = g.centers(np.argwhere(vmap.dense() != State.EMPTY))
    for p, c in zip(pts[free][:50], clear[free][:50], strict=True):
        assert np.linalg.norm(blocked - p, axis=1).min() >= c
    # fcl agrees on what collides: a small ball in free space does not, one at an obstacle does
    co = fs.collision_object()

    def collides(p, r):
        ball = fcl.CollisionObject(fcl.Sphere(r), fcl.Transform(np.eye(3), np.asarray(p)))
        return fcl.collide(ball, co, fcl.CollisionRequest(), fcl.CollisionResult()) > 0

    deep = pts[free][np.argmax(clear[free])]
    assert not collides(deep, 0.5 * clear[free].max())
    assert collides(blocked[0], 0.0004)


def test_export_errors(explored, tmp_path, capsys):
    _, _, path = explored
    assert cli.main(["export", str(path), "--format", "stl"]) == 2
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"nope")
    assert cli.main(["export", str(bad), "--format", "bt"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and all(e.startswith("explorer: error:") for e in err)
    assert not (tmp_path / "bad.bt").exists()
    assert set(FORMATS) >= {"bt", "ot", "points.ply"}
