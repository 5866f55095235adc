"""Grasp planning: the independent free-space check, ranking, empty and malformed maps.

Maps come from a synthetic sweep (:func:`synthetic_map`): the compliant finger's
distal link (a 20 x 20 x 60 mm box) is placed by exact geometry at poses that
do not penetrate the object or the table — hugging every side and the top at
0.5 mm, and on a coarse grid elsewhere — and run through the real
:class:`~explorer.sweeping.sweeper.Sweeper`; then it pokes the faces with its tip (a
contact) at a few points, which opens contact sets that localize at once
(their normals come from the sweeper, as in an episode).
"""

from __future__ import annotations

import functools
import json
import math
from typing import Any

import numpy as np
import pytest

from explorer.exceptions import InvalidInputError, MapFormatError
from explorer.grasping.grasps import GraspOptions, hand_regions, plan, plan_grasps, write_grasps
from explorer.io.map_io import map_arrays, save_map
from explorer.map.voxel_map import State, VoxelMap
from explorer.sweeping.sweeper import Sweeper, SweeperOptions
from robots.hand import panda_hand_geometry
from robots.poses import make_pose, rotation_about
from robots.shapes import Box
from sim.objects import build_shape
from tests.explorer.helpers import separation

LINK = Box((0.02, 0.02, 0.06))
HALF = 0.01, 0.03  # link half width, half length [m]
SEP = 0.0005  # how far [m] hugging poses stay off the object
BOX_SPEC: dict[str, Any] = {"kind": "box", "size": [0.06, 0.04, 0.08], "position": [0.5, 0.0, 0.04],
                            "yaw": 0.0}
CYL_SPEC: dict[str, Any] = {"kind": "cylinder", "radius": 0.025, "height": 0.08,
                            "position": [0.5, 0.0, 0.04], "yaw": 0.0}


def _object_pose(spec: dict[str, Any]) -> np.ndarray:
    return make_pose(rotation_about([0, 0, 1], float(spec.get("yaw", 0.0))), spec["position"])


def _vertical(p: np.ndarray, yaw: float = 0.0) -> np.ndarray:
    return make_pose(rotation_about([0, 0, 1], yaw), p)


def _horizontal(p: np.ndarray, direction: np.ndarray) -> np.ndarray:
    """Link with its axis (z) along ``direction`` (horizontal unit vector)."""
    z = direction / np.linalg.norm(direction)
    x = np.array([0.0, 0.0, 1.0])
    return make_pose(np.column_stack([x, np.cross(z, x), z]), p)


def _faces(spec: dict[str, Any]) -> list[tuple[np.ndarray, np.ndarray]]:
    """Points on the object's sides (x, y, z of each point, outward horizontal normal)."""
    c = np.asarray(spec["position"], dtype=float)
    pts = []
    if spec["kind"] == "box":
        sx, sy, _ = spec["size"]
        for axis, half, other in ((0, sx / 2, sy / 2), (1, sy / 2, sx / 2)):
            for sign in (-1.0, 1.0):
                n = np.zeros(3)
                n[axis] = sign
                t = np.zeros(3)
                t[1 - axis] = 1.0
                for s in np.arange(-other - 0.02, other + 0.0201, 0.004):
                    pts.append((c + n * half + t * s, n))
    else:
        r = spec["radius"]
        for a in np.arange(0.0, 2 * np.pi, 0.004 / (r + HALF[0])):
            n = np.array([math.cos(a), math.sin(a), 0.0])
            pts.append((c + n * r, n))
    return pts


def synthetic_map(spec: dict[str, Any], resolution: float = 0.001) -> tuple[VoxelMap, Sweeper]:
    """A map of ``spec`` from exact non-penetrating finger poses (see the module docstring)."""
    shape = build_shape(spec)
    T_obj = _object_pose(spec)
    top = float(spec["position"][2]) + (spec["size"][2] if spec["kind"] == "box"
                                        else spec["height"]) / 2
    lo = np.asarray(spec["position"]) - 0.07
    hi = np.asarray(spec["position"]) + 0.07
    lo[2], hi[2] = 0.0, top + 0.04
    vmap = VoxelMap.from_bounds(lo, hi, resolution)
    sw = Sweeper(vmap, {"distal": LINK}, ["distal"], SweeperOptions(margin=0.0005))
    slab = Box((1.0, 1.0, 0.1))
    T_table = make_pose(None, [0.5, 0.0, -0.05])

    def clear(T: np.ndarray, sep: float = 0.9 * SEP) -> bool:
        return separation(LINK, T, shape, T_obj) >= sep and separation(LINK, T, slab, T_table) > 0

    poses = []
    for p, n in _faces(spec):  # hug the sides: vertical and horizontal (tangent) links
        yaw = math.atan2(n[1], n[0])
        for z in np.arange(HALF[1] + 0.001, top + HALF[1], 0.006):
            poses.append(_vertical(np.array([*(p + n * (HALF[0] + SEP))[:2], z]), yaw))
        for z in np.arange(HALF[0] + 0.001, top + HALF[0], 0.006):
            q = p + n * (HALF[0] + SEP)
            poses.append(_horizontal(np.array([q[0], q[1], z]), np.cross(n, [0.0, 0.0, 1.0])))
    c = np.asarray(spec["position"])
    for x in np.arange(lo[0], hi[0] + 1e-9, 0.004):  # hug the top
        for y in np.arange(lo[1], hi[1] + 1e-9, 0.004):
            poses.append(_vertical(np.array([x, y, top + HALF[1] + SEP])))
    for x in np.arange(lo[0], hi[0] + 1e-9, 0.012):  # coarse grid everywhere else
        for y in np.arange(lo[1], hi[1] + 1e-9, 0.012):
            for z in np.arange(HALF[1] + 0.001, hi[2], 0.012):
                poses.append(_vertical(np.array([x, y, z])))
    for T in poses:
        if clear(T):
            sw.update({"distal": T}, False)
    # pokes: the tip face flush on a side, then away
    away = _vertical(np.array([c[0], c[1], hi[2] + 0.2]))
    pokes = []
    if spec["kind"] == "box":
        sx, sy, _ = spec["size"]
        for axis, half in ((0, sx / 2), (1, sy / 2)):
            for sign in (-1.0, 1.0):
                n = np.zeros(3)
                n[axis] = sign
                t = np.zeros(3)
                t[1 - axis] = 1.0
                for s in (-0.008, 0.0, 0.008):
                    for z in (0.03, 0.045, 0.06):
                        pokes.append((c + n * half + t * s + [0, 0, z - c[2]], n))
    else:
        for a in np.arange(0.0, 2 * np.pi - 1e-9, np.pi / 6):
            n = np.array([math.cos(a), math.sin(a), 0.0])
            for z in (0.03, 0.045, 0.06):
                pokes.append((c + n * spec["radius"] + [0, 0, z - c[2]], n))
    for p, n in pokes:
        T = _horizontal(p + n * (HALF[1] + 0.0002), -n)
        sw.update({"distal": T}, True)
        sw.update({"distal": away}, False)
    return vmap, sw


@functools.cache
def cached_map(kind: str) -> tuple[VoxelMap, Sweeper]:
    """The synthetic map of the box or the cylinder (built once per test session)."""
    return synthetic_map(BOX_SPEC if kind == "box" else CYL_SPEC)


@pytest.fixture
def box_map() -> tuple[VoxelMap, Sweeper]:
    return cached_map("box")


@pytest.fixture
def cylinder_map() -> tuple[VoxelMap, Sweeper]:
    return cached_map("cylinder")


def _saved(tmp_path, vmap: VoxelMap, sw: Sweeper):
    return save_map(tmp_path / "map.npz", vmap, sw.sets)


def _points_in_box(R, p, center, half, spacing):
    axes = [np.linspace(-h, h, max(2, math.ceil(2 * h / spacing) + 1)) for h in half]
    local = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3) + center
    return local @ R.T + p


def independent_check(vmap: VoxelMap, cand, opt: GraspOptions, dense=None) -> tuple[int, int]:
    """Points of the jaws not in Empty voxels, and points checked.

    Each finger box (from the URDF), at the candidate's pose and width, is swept
    continuously along the approach (``opt.approach_distance`` back) and along
    the closing direction to ``opt.stop_margin`` short of the contacts, and the
    swept box is sampled at half a voxel. Uses only the map's states, the hand's
    URDF boxes and the candidate's pose, width and contact separation.
    """
    geo = panda_hand_geometry()
    R = cand.rotation
    p = np.asarray(cand.position)
    g = vmap.grid
    bad = total = 0
    stop = cand.contact_separation + 2 * opt.stop_margin
    approach = opt.approach_distance
    dense = vmap.dense() if dense is None else dense
    for box in geo.boxes:
        if not box.side:
            continue
        c, h = box.at(cand.width)
        c = c - [0.0, 0.0, geo.tcp]
        travel = (cand.width - stop) / 2
        sweeps = (
            (c - [0.0, 0.0, opt.approach_distance / 2], h + np.array([0, 0, approach / 2])),
            (c - [0.0, box.side * travel / 2, 0.0], h + np.array([0.0, travel / 2, 0.0])),
        )
        for sc, sh in sweeps:
            pts = _points_in_box(R, p, sc, sh, vmap.resolution / 2)
            ijk = g.index_of(pts)
            inside = g.in_grid(ijk)
            st = dense[tuple(ijk[inside].T)]
            bad += int(np.sum(st != State.EMPTY))
            total += len(st)
            assert np.all(pts[~inside][:, 2] > 0.0), "a jaw beyond the target hits the table"
    return bad, total


@pytest.mark.slow
@pytest.mark.parametrize("which", ["box_map", "cylinder_map"])
def test_kept_candidates_jaws_and_approach_lie_in_empty_voxels(which, request, tmp_path):
    vmap, sw = request.getfixturevalue(which)
    opt = GraspOptions()
    cands = plan_grasps(_saved(tmp_path, vmap, sw), opt)
    assert len(cands) >= 5
    dense = vmap.dense()
    for c in cands:
        bad, total = independent_check(vmap, c, opt, dense)
        assert total > 1000
        assert bad == 0, c.reason
        assert c.width <= 0.08 + 1e-12
        assert abs(np.linalg.norm(c.quaternion_xyzw) - 1) < 1e-9


def test_candidates_are_ranked_and_json_has_the_contract_fields(box_map, tmp_path):
    vmap, sw = box_map
    path = _saved(tmp_path, vmap, sw)
    cands = plan_grasps(path)
    scores = [c.score for c in cands]
    assert scores == sorted(scores, reverse=True)
    j, png = write_grasps(cands, tmp_path / "out", path)
    data = json.loads(j.read_text())
    assert isinstance(data, list) and len(data) == len(cands)
    for entry in data:
        assert {"position", "quaternion_xyzw", "width", "score", "reason"} <= set(entry)
    assert png.stat().st_size > 1000
    # hand convention: y of the quaternion's rotation is the closing direction
    c = cands[0]
    x, y, z, w = c.quaternion_xyzw
    Ry = np.array([2 * (x * y - z * w), 1 - 2 * (x * x + z * z), 2 * (y * z + x * w)])
    np.testing.assert_allclose(Ry, c.closing, atol=1e-9)


def test_pairs_too_wide_for_the_hand_are_said_so(box_map):
    vmap, sw = box_map
    result = plan(vmap, GraspOptions(jaw_clearance=0.03), arrays=map_arrays(vmap, sw.sets))
    assert result.candidates == () and result.pairs == 0
    assert result.rejected["too wide"] > 0
    assert "wider than the hand's 80 mm opening" in result.message


def test_ranking_prefers_the_better_antipodal_pair(box_map):
    vmap, sw = box_map
    from explorer.io.map_io import map_arrays

    arrays = map_arrays(vmap, sw.sets)
    best = plan_grasps(vmap, arrays=arrays)[0]
    # tilt one set of the best pair by 10 deg (inside the 25 deg friction cone, so the pair
    # survives): its candidates must now rank lower
    tilted = dict(arrays)
    normals = arrays["set_normals"].copy()
    k = best.contacts[0]
    normals[k] = rotation_about([0, 0, 1], np.deg2rad(10)) @ normals[k]
    tilted["set_normals"] = normals
    again = plan_grasps(vmap, arrays=tilted)
    with_k = [c.score for c in again if k in c.contacts]
    assert with_k and max(with_k) < best.score
    assert again[0].score >= best.score - 1e-12


def test_a_map_without_localized_surface_gives_no_grasps_plainly(tmp_path):
    vmap = VoxelMap.from_bounds([0.4, -0.1, 0.0], [0.6, 0.1, 0.15], 0.002)
    vmap.set_states([[10, 10, 10]], State.EMPTY)
    p = save_map(tmp_path / "map.npz", vmap, ())
    result = plan(p)
    assert result.candidates == ()
    assert "no localized surface" in result.message
    j, _ = write_grasps([], tmp_path / "out")
    assert json.loads(j.read_text()) == []


def test_table_contacts_are_not_the_object(box_map):
    vmap, sw = box_map
    from explorer.io.map_io import map_arrays

    arrays = dict(map_arrays(vmap, sw.sets))
    # move every set to the table top: nothing is left to grasp
    g = vmap.grid
    status = arrays["set_status"]
    keys = []
    offsets = [0]
    for i in range(len(status)):
        ijk = np.array([[10 + i, 10, 0]])
        keys.append(g.linear(ijk))
        offsets.append(offsets[-1] + 1)
    arrays["set_voxels"] = np.concatenate(keys)
    arrays["set_offsets"] = np.asarray(offsets)
    arrays["set_normals"] = np.tile([0.0, 0.0, 1.0], (len(status), 1))
    result = plan(vmap, arrays=arrays)
    assert result.candidates == ()
    assert result.skipped_table == int(np.sum(status == 1))
    assert "on the table" in result.message


def test_errors_for_other_schemas_and_formats(tmp_path):
    bad = tmp_path / "map.npz"
    np.savez(bad, schema=np.array("voxel-map/0"), resolution=np.array(0.001),
             origin=np.zeros(3), states=np.zeros((1, 1, 1), np.uint8))
    with pytest.raises(MapFormatError, match="voxel-map/1"):
        plan_grasps(bad)
    other = tmp_path / "map.bt"
    other.write_bytes(b"# Octomap OcTree binary file\n")
    with pytest.raises(MapFormatError, match="unknown map format"):
        plan_grasps(other)
    text = tmp_path / "notzip.npz"
    text.write_text("hello")
    with pytest.raises(MapFormatError, match="not a readable npz"):
        plan_grasps(text)
    with pytest.raises(InvalidInputError):
        GraspOptions(friction_angle=2.0)


def test_regions_cover_the_whole_hand():
    geo = panda_hand_geometry()
    regions = hand_regions(0.06, 0.046, GraspOptions(), geo)
    names = {n for n, _, _ in regions}
    assert {f"approach:{b.name}" for b in geo.boxes} <= names
    assert {f"closing:{b.name}" for b in geo.boxes if b.side} <= names
