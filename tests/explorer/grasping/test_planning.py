"""Planning and ranking: kept candidates lie in Empty voxels, better pairs rank higher.

The maps are :mod:`tests.explorer.grasping.synthetic`'s; the free-space check of every kept
candidate is :func:`~tests.explorer.grasping.synthetic.independent_check`, which shares no
code with the planner.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from explorer.grasping import GraspOptions, dedupe, plan, plan_grasps, write_grasps
from explorer.io.map_io import map_arrays, save_map
from explorer.map.voxel_map import State, VoxelMap
from robots.poses import rotation_about
from tests.explorer.grasping.synthetic import independent_check, saved_map


@pytest.mark.slow
@pytest.mark.parametrize("which", ["box_map", "cylinder_map"])
def test_kept_candidates_jaws_and_approach_lie_in_empty_voxels(which, request, tmp_path):
    vmap, sw = request.getfixturevalue(which)
    opt = GraspOptions()
    cands = plan_grasps(saved_map(tmp_path, vmap, sw), opt)
    assert len(cands) >= 5
    dense = vmap.dense()
    for c in cands:
        bad, total = independent_check(vmap, c, opt, dense)
        assert total > 1000
        assert bad == 0, c.reason
        assert c.width <= 0.08 + 1e-12
        assert abs(np.linalg.norm(c.quaternion_xyzw) - 1) < 1e-9


def test_pairs_too_wide_for_the_hand_are_said_so(box_map):
    vmap, sw = box_map
    result = plan(vmap, GraspOptions(jaw_clearance=0.03), arrays=map_arrays(vmap, sw.sets))
    assert result.candidates == () and result.pairs == 0
    assert result.rejected["too wide"] > 0
    assert "wider than the hand's 80 mm opening" in result.message


def test_ranking_prefers_the_better_antipodal_pair(box_map):
    vmap, sw = box_map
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


def test_dedupe_drops_near_duplicates_of_a_better_candidate(box_map):
    vmap, sw = box_map
    cands = plan_grasps(vmap, arrays=map_arrays(vmap, sw.sets))
    assert len(cands) >= 2
    opt = GraspOptions()
    assert dedupe(cands, opt) == cands  # plan already deduped them
    twice = [c for c in cands for _ in range(2)]
    assert dedupe(twice, opt) == cands
