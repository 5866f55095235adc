"""Generated test objects: every family x test seed is a sound, placed, loadable solid."""

import math

import manifold3d as mf
import numpy as np
import pybullet as pb
import pytest

from sim.exceptions import ObjectSpecError
from sim.generated import (
    FAMILIES,
    MAX_SIZE,
    MAX_TRIANGLES,
    MIN_FEATURE,
    MIN_SIZE,
    OVERHANG_VARIANTS,
    REACH_X,
    REACH_Y,
    TEST_SEEDS,
    TEST_SET,
    UnknownFamilyError,
    body_count,
    generate,
)
from sim.objects import build_shape, create_object

ALL = [(f, s) for f in FAMILIES for s in TEST_SEEDS]


def test_the_test_set_is_20_objects_family_major():
    assert len(FAMILIES) >= 5 and len(TEST_SET) == 20
    assert TEST_SET[:4] == tuple((FAMILIES[0], s) for s in range(100, 104))


@pytest.mark.parametrize(("family", "seed"), ALL)
def test_every_test_object_is_one_closed_solid_within_the_size_bounds(family, seed):
    g = generate(family, seed)
    tm = g.mesh.to_trimesh()
    assert tm.is_watertight and tm.is_winding_consistent and tm.volume > 0
    assert body_count(tm) == 1
    assert len(tm.faces) < MAX_TRIANGLES
    ext = tm.extents
    assert MIN_SIZE <= ext.max() <= MAX_SIZE and ext.min() >= MIN_FEATURE
    lo, hi = g.mesh.local_bounds()
    np.testing.assert_allclose(lo + hi, 0.0, atol=1e-12)  # frame at the centre of the bounds


@pytest.mark.parametrize(("family", "seed"), ALL)
def test_every_test_object_stands_on_the_table_within_reach(family, seed):
    g = generate(family, seed)
    assert 0.0 <= g.yaw < 2 * math.pi
    c, s = math.cos(g.yaw), math.sin(g.yaw)
    v = g.mesh.vertices @ np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]).T + g.position
    assert v[:, 2].min() == pytest.approx(0.0, abs=1e-12)
    assert REACH_X[0] - 1e-9 <= v[:, 0].min() and v[:, 0].max() <= REACH_X[1] + 1e-9
    assert REACH_Y[0] - 1e-9 <= v[:, 1].min() and v[:, 1].max() <= REACH_Y[1] + 1e-9


def test_same_seed_same_object_other_seed_other_object():
    for family in FAMILIES:
        a, b = generate.__wrapped__(family, 100), generate.__wrapped__(family, 100)
        assert np.array_equal(a.mesh.vertices, b.mesh.vertices)
        assert np.array_equal(a.mesh.faces, b.mesh.faces)
        assert (a.position, a.yaw) == (b.position, b.yaw)
        c = generate(family, 101)
        assert a.mesh.vertices.shape != c.mesh.vertices.shape or not np.allclose(
            a.mesh.vertices, c.mesh.vertices
        )
        assert a.yaw != c.yaw


def test_superquadrics_span_round_to_boxy():
    e = np.array([generate("superquadric", s).params["exponents"] for s in range(20)])
    assert e.min() < 0.3 and e.max() > 0.8 and np.all((e >= 0.1) & (e <= 1.0))


def test_polyhedra_are_thick_in_every_direction():
    for s in TEST_SEEDS:
        assert generate("polyhedron", s).params["min_width"] >= MIN_FEATURE


def _section(family, seed):
    mesh = generate(family, seed).mesh
    solid = mf.Manifold(mf.Mesh64(np.asarray(mesh.vertices), mesh.faces.astype(np.uint64)))
    return solid.slice(0.0)  # the frame is at mid-height


@pytest.mark.parametrize("seed", TEST_SEEDS)
def test_extrusions_have_notches_and_walls_at_least_25_mm_wide(seed):
    section = _section("extrusion", seed)
    assert section.hull().area() - section.area() >= MIN_FEATURE * 0.015  # a real notch
    r, miter = 0.5 * MIN_FEATURE - 1e-4, mf.JoinType.Miter
    area = section.area()
    opened = section.offset(-r, miter, 4.0).offset(r, miter, 4.0)  # gone: walls under 2r
    closed = section.offset(r, miter, 4.0).offset(-r, miter, 4.0)  # filled: notches under 2r
    assert abs(opened.area() - area) < 1e-3 * area
    assert abs(closed.area() - area) < 1e-3 * area
    for notch in generate("extrusion", seed).params["notches"]:
        assert notch["width"] >= MIN_FEATURE


def test_overhangs_leave_room_for_the_finger_under_them():
    seen = set()
    for s in range(100, 106):
        p = generate("overhang", s).params
        seen.add(p["variant"])
        assert p["clearance"] >= MIN_FEATURE
        if p["variant"] == "handle":
            assert min(p["opening"]) >= MIN_FEATURE
        else:
            assert np.min(p["overhang"]) >= MIN_FEATURE
    assert seen == set(OVERHANG_VARIANTS)


def test_unknown_family_and_bad_seed_are_refused():
    with pytest.raises(UnknownFamilyError, match="superquadric"):
        generate("teapot", 1)
    for seed in (-1, 1.5, "3", True):
        with pytest.raises(ValueError, match="integer >= 0"):
            generate("union", seed)
    with pytest.raises(ObjectSpecError, match="families"):
        build_shape({"kind": "generated", "family": "teapot", "seed": 1})


@pytest.mark.parametrize(("family", "seed"), ALL)
def test_every_test_object_loads_in_pybullet_where_it_was_placed(family, seed):
    g = generate(family, seed)
    cid = pb.connect(pb.DIRECT)
    try:
        obj = create_object(g.spec(), cid)
        assert obj.placement["family"] == family and obj.placement["seed"] == seed
        np.testing.assert_allclose(obj.placement["position"], g.position, atol=1e-12)
        lo, hi = pb.getAABB(obj.body, -1, physicsClientId=cid)
        # pybullet pads an AABB by 1 mm (a concave mesh's compound of pieces twice: piece
        # and compound) beyond the skin the collision surface has (and a .obj is read in float32)
        assert lo[2] > -0.002 - obj.margin - 1e-6 and hi[2] > 0.9 * g.mesh.to_trimesh().extents[2]
    finally:
        pb.disconnect(cid)


def test_scale_applies_to_a_generated_object():
    spec = {"kind": "generated", "family": "union", "seed": 100, "scale": 0.5}
    base = generate("union", 100).mesh
    np.testing.assert_allclose(build_shape(spec).vertices, 0.5 * base.vertices)
    assert build_shape({**spec, "scale": 1.0}) is base
