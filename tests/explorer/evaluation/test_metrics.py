"""Metrics against known geometry, on maps built by hand."""

import numpy as np
import pytest

from explorer.evaluation.metrics import contact_errors_mm, coverage, coverage_within, map_metrics
from explorer.evaluation.solids import Solid, surface_distance, surface_samples, table_solid
from explorer.evaluation.soundness import soundness_violations, strict_soundness_violations
from explorer.map.voxel_map import State, VoxelMap
from robots.poses import make_pose
from robots.shapes import Box, Sphere

RES = 0.001


def _box_world():
    vmap = VoxelMap.from_bounds([-0.05, -0.05, 0.0], [0.05, 0.05, 0.1], RES)
    box = Solid(Box((0.04, 0.04, 0.04)), make_pose(None, [0.0, 0.0, 0.02]), "box")
    return vmap, box


def test_contact_error_is_distance_to_surface_minus_half_a_voxel():
    vmap, box = _box_world()
    # voxel centres 0.5 mm and 2.5 mm outside the +x face (x = 0.02): errors 0 and 2 mm
    g = vmap.grid
    ijk = g.index_of([[0.0205, 0.0, 0.02], [0.0225, 0.0, 0.02]])
    vmap.set_states(ijk, State.CONTACT)
    err = contact_errors_mm(vmap, [box])
    assert sorted(err.round(9).tolist()) == [0.0, 2.0]
    m = map_metrics(vmap, box)
    assert m["contact_error_max_mm"] == pytest.approx(2.0)
    assert m["contact_error_mean_mm"] == pytest.approx(1.0)


def test_soundness_counts_empty_voxels_inside_the_object():
    vmap, _ = _box_world()
    # the +x face at 20.25 mm, inside a voxel
    box = Solid(Box((0.0405, 0.04, 0.04)), make_pose(None, [0.0, 0.0, 0.02]), "box")
    g = vmap.grid
    inside = g.index_of([[0.0, 0.0, 0.02], [0.019, 0.0, 0.02]])
    outside = g.index_of([[0.03, 0.0, 0.02]])
    straddle = g.index_of([[0.0201, 0.0, 0.02]])  # centre 20.5 mm: outside, cube overlaps
    vmap.set_states(np.concatenate([inside, outside]), State.EMPTY)
    assert soundness_violations(vmap, [box]) == 2
    assert strict_soundness_violations(vmap, [box]) == 2
    vmap.set_states(straddle, State.EMPTY)
    assert soundness_violations(vmap, [box]) == 2  # centre outside
    assert strict_soundness_violations(vmap, [box]) == 3  # but its cube meets the box


def test_table_counts_as_true_geometry():
    vmap = VoxelMap.from_bounds([-0.01, -0.01, -0.005], [0.01, 0.01, 0.005], RES)
    vmap.set_states(vmap.grid.index_of([[0.0, 0.0, -0.002]]), State.EMPTY)
    assert soundness_violations(vmap, [table_solid(0.0)]) == 1
    d = surface_distance([table_solid(0.0)], np.array([[0.0, 0.0, 0.003], [0.0, 0.0, -0.001]]))
    np.testing.assert_allclose(d, [0.003, 0.001])


def test_coverage_of_a_fully_contacted_surface_is_one():
    vmap = VoxelMap.from_bounds([-0.03] * 3, [0.03] * 3, RES)
    ball = Solid(Sphere(0.02), np.eye(4), "ball")
    g = vmap.grid
    ijk = np.argwhere(np.ones(g.shape, bool))
    c = g.centers(ijk)
    shell = np.abs(np.linalg.norm(c, axis=1) - 0.02) < RES
    vmap.set_states(ijk[shell], State.CONTACT)
    assert coverage(vmap, ball, table_z=None) == pytest.approx(1.0)
    half = shell & (c[:, 0] > 0)
    vmap.set_states(ijk[shell & ~half], State.EMPTY)
    assert coverage(vmap, ball, table_z=None) == pytest.approx(0.5, abs=0.03)


def _brute_coverage(vmap, solid, states, table_z, distance=0.005, band=0.002):
    pts = surface_samples(solid)
    pts = pts[pts[:, 2] > table_z + band]
    c = vmap.grid.centers(np.argwhere(np.isin(vmap.dense(), states)))
    d = np.sqrt(((pts[:, None, :] - c[None]) ** 2).sum(-1)).min(axis=1)
    return float((d <= distance).mean())


def test_coverage_5mm_counts_surface_points_within_5mm_of_a_contact_centre():
    vmap = VoxelMap.from_bounds([-0.03, -0.03, 0.0], [0.03, 0.03, 0.05], RES)
    box = Solid(Box((0.04, 0.04, 0.04)), make_pose(None, [0.0, 0.0, 0.02]), "box")
    g = vmap.grid
    # a contact strip 1 mm off the +x face, 10 mm wide, and a possible contact off the top
    strip = g.index_of([[0.0205, y, z] for y in np.arange(-0.005, 0.0051, RES)
                        for z in np.arange(0.01, 0.03, RES)])
    top = g.index_of([[x, y, 0.0405] for x in np.arange(-0.01, 0.011, RES)
                      for y in np.arange(-0.01, 0.011, RES)])
    vmap.set_states(strip, State.CONTACT)
    vmap.set_states(top, State.POSSIBLE_CONTACT)
    only = coverage_within(vmap, box, (State.CONTACT,), 0.0)
    both = coverage_within(vmap, box, (State.CONTACT, State.POSSIBLE_CONTACT), 0.0)
    assert only == _brute_coverage(vmap, box, (State.CONTACT,), 0.0)
    assert both == _brute_coverage(vmap, box, (State.CONTACT, State.POSSIBLE_CONTACT), 0.0)
    # the strip and its 5 mm band cover (20 x 30 mm) of the box's 8000 mm^2 above the table band
    assert only == pytest.approx(20 * 30 / (4 * 40 * 38 + 40 * 40), abs=0.01)
    assert both > only
    m = map_metrics(vmap, box)
    assert m["coverage_5mm"] == only and m["coverage_5mm_bound"] == both


def test_metrics_without_contacts_are_null_not_invented():
    vmap, box = _box_world()
    m = map_metrics(vmap, box)
    assert m["contact_error_max_mm"] is None and m["contact_error_mean_mm"] is None
    assert m["contact_error_p95_mm"] is None
    assert m["coverage"] == 0.0 and m["coverage_5mm"] == 0.0
    assert m["soundness_violations"] == 0
    assert m["map_nodes"] == 1


@pytest.mark.parametrize("shape", [Box((0.04, 0.03, 0.05)), Sphere(0.03)])
def test_coverage_scorer_equals_coverage_of_each_contact_set(shape):
    """The compare table's fast scorer gives :func:`coverage`'s figure, set by set."""
    from explorer.evaluation.metrics import CoverageScorer

    vmap = VoxelMap.from_bounds([-0.035, -0.04, 0.0], [0.04, 0.04, 0.07], RES)
    obj = Solid(shape, make_pose(np.eye(3), [0.0, 0.0, 0.025]), "obj")
    g = vmap.grid
    score = CoverageScorer(g, obj)
    rng = np.random.default_rng(3)
    near = g.index_of(surface_samples(obj, 4000, seed=7))  # on the surface, some off the grid
    near = near[g.in_grid(near)]
    corner = np.array([[0, 0, 0], [g.shape[0] - 1, g.shape[1] - 1, g.shape[2] - 1]])
    figures = []
    for n in (0, 1, 40, 400, 3000):
        ijk = np.concatenate([near[rng.choice(len(near), n, replace=False)], corner])
        fresh = VoxelMap.from_bounds([-0.035, -0.04, 0.0], [0.04, 0.04, 0.07], RES)
        fresh.set_states(ijk, np.full(len(ijk), State.CONTACT, dtype=np.uint8))
        expected = coverage(fresh, obj)
        assert score(ijk) == expected
        figures.append(expected)
    assert figures[0] == 0.0 and figures[-1] > 0.5  # the check saw no-contact and rich sets
    assert score(np.empty((0, 3), np.int64)) == 0.0  # and marks nothing between calls
