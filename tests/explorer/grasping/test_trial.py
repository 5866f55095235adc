"""Grasp trials: the top-5 candidates on synthetic-sweep maps of the box and the cylinder succeed.

The maps come from :func:`tests.explorer.grasping.synthetic.synthetic_map` (exact
non-penetrating finger poses through the real sweeper). Grasps on the maps of
closed-loop episodes are tested in :mod:`tests.explorer.strategies.test_strategy_grasp`.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from explorer.exceptions import InvalidInputError
from explorer.grasping import TrialOptions, plan_grasps, run_trial, try_grasps
from explorer.io.map_io import map_arrays
from tests.explorer.grasping.synthetic import BOX_SPEC, CYL_SPEC, cached_map


@pytest.fixture(scope="module", params=["box", "cylinder"])
def planned(request):
    spec = BOX_SPEC if request.param == "box" else CYL_SPEC
    vmap, sw = cached_map(request.param)
    return spec, plan_grasps(vmap, arrays=map_arrays(vmap, sw.sets))


@pytest.mark.slow
def test_top5_success_rate_at_least_80_percent(planned):
    spec, cands = planned
    report = try_grasps(cands, spec, top=5, seed=0)
    assert report["tried"] == 5
    assert report["success_rate"] >= 0.8, report
    for t in report["trials"]:
        assert not t["touched_early"]


def test_a_grasp_of_thin_air_fails(planned):
    spec, cands = planned
    best = cands[0]
    away = dataclasses.replace(best, position=tuple(np.add(best.position, [0.0, 0.15, 0.0])))
    result = run_trial(away, spec)
    assert not result.success
    assert result.rise < 0.01


def test_trials_are_deterministic(planned):
    spec, cands = planned
    a = run_trial(cands[0], spec, seed=3)
    b = run_trial(cands[0], spec, seed=3)
    assert a == b


def test_bad_inputs():
    with pytest.raises(InvalidInputError):
        TrialOptions(mass=0.0)
    with pytest.raises(InvalidInputError):
        try_grasps([], BOX_SPEC, top=0)
    assert try_grasps([], BOX_SPEC)["success_rate"] is None
