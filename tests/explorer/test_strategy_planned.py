"""The ``planned`` strategy: safety properties on short episodes, goals, and a cost plug-in.

What holds for determinism: goal poses (probes, narrowing poses, IK) are seeded from
the episode's generator and repeat exactly; OMPL's own random numbers are seeded once
per process and BIT* is cut off by a wall-clock budget, so paths — and with them the
episode — are not bit-for-bit repeatable. Tests assert properties, never paths.
"""

from __future__ import annotations

import sys
import textwrap
from functools import cache
from pathlib import Path

import numpy as np
import pytest

from explorer.episode import EpisodeConfig, EpisodeResult, run_episode
from explorer.strategies import make_strategy
from explorer.strategies.planned import DEFAULT_COST, PlannedStrategy
from explorer.strategies.planned_goals import frontier_with_outside, probe_poses
from planners.exceptions import UnknownPlannerError
from planners.map_view import EMPTY, UNEXPLORED, MapSnapshot
from robots.finger import FingerSpec
from robots.kinematics import FingerArmKinematics
from robots.shapes import Box

REF = "explorer.strategies.planned:PlannedStrategy"
BOX = {"kind": "box", "size": [0.06, 0.04, 0.08]}
BUDGET = 16.0


@cache
def _episode(cost: str | None = None, budget: float = BUDGET) -> EpisodeResult:
    opts = {} if cost is None else {"cost": cost}
    return run_episode(EpisodeConfig(object=BOX, strategy=REF, strategy_options=opts,
                                     budget=budget), record=True)


def test_made_by_path_with_cost() -> None:
    s = make_strategy(REF, cost="narrowing=2,path_length=1")
    assert isinstance(s, PlannedStrategy)
    assert s.describe()["cost"] == "narrowing=2,path_length=1"
    assert PlannedStrategy().describe()["cost"] == "narrowing=5,frontier=1,path_length=1"
    assert DEFAULT_COST.startswith("narrowing")


def test_unknown_planner_fails_at_construction() -> None:
    with pytest.raises(UnknownPlannerError):
        PlannedStrategy(planner="rrt")


def _snapshot(states: np.ndarray) -> MapSnapshot:
    class View:
        resolution = 0.002
        origin = np.array([0.44, -0.06, 0.0])
        shape = states.shape

        def dense_states(self) -> np.ndarray:
            return states

        def open_set_points(self) -> np.ndarray:
            return np.empty((0, 3))

    return MapSnapshot.of(View())


def test_frontier_counts_outside_as_free_but_not_the_table() -> None:
    states = np.full((10, 8, 6), UNEXPLORED, dtype=np.uint8)
    ijk, n = frontier_with_outside(states)
    on_boundary = ((ijk[:, 0] == 0) | (ijk[:, 0] == 9) | (ijk[:, 1] == 0) | (ijk[:, 1] == 7)
                   | (ijk[:, 2] == 5))
    assert on_boundary.all()  # the bottom layer touches only the table
    assert len(ijk) == 10 * 8 * 6 - 8 * 6 * 5
    top = ijk[:, 2] == 5
    assert np.all(n[top & (ijk[:, 0] == 4) & (ijk[:, 1] == 4)] == [0.0, 0.0, -1.0])
    states[:, :, 3:] = EMPTY  # the upper half swept: the frontier moves down into the grid
    ijk, n = frontier_with_outside(states)
    assert np.all(ijk[:, 2] <= 2) and np.any(ijk[:, 2] == 2)


def test_probe_poses_are_seeded_and_reach_past_the_frontier() -> None:
    snap = _snapshot(np.full((70, 60, 60), UNEXPLORED, dtype=np.uint8))
    distal = Box((0.02, 0.02, 0.06))
    centre = snap.origin + 0.5 * np.array(snap.shape) * snap.resolution
    a = probe_poses(snap, distal, np.random.default_rng(4), centre)
    b = probe_poses(snap, distal, np.random.default_rng(4), centre)
    assert len(a) == len(b) > 0
    for pa, pb in zip(a, b, strict=True):
        assert np.array_equal(pa.pose, pb.pose)
        axis = pa.pose[:3, 2]
        assert axis[2] < 0.0  # the finger points down
        tip = pa.pose[:3, 3] + 0.03 * axis
        assert np.linalg.norm(tip - pa.target) == pytest.approx(0.025, abs=1e-9)


@pytest.mark.slow
def test_short_episode_is_safe_sound_and_reports_planning_time() -> None:
    r = _episode()
    m = r.metrics
    assert m["rigid_collisions"] == 0
    assert m["soundness_violations"] == 0
    # reported, not bounded here: speed is measured by `explorer compare`, not in timed tests
    assert m["planning_time_p50_s"] is not None and m["planning_time_p50_s"] > 0.0
    stats = r.strategy["stats"]
    assert isinstance(stats, dict) and stats["paths"] >= 2
    assert m["contacts_detected"] >= 1  # it reached the object
    assert m["free_coverage"] > 0.0


def _distal_corners(q_arm: np.ndarray) -> np.ndarray:
    kin = FingerArmKinematics()
    lo, hi = kin.spec.distal.local_bounds()
    c = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                  for z in (lo[2], hi[2])])
    out = []
    for q in q_arm[::12]:
        T = kin.link_poses(q)[FingerSpec.DISTAL]
        out.append(c @ T[:3, :3].T + T[:3, 3])
    return np.asarray(out)


def _inside(corners: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Per sample: whether any corner of the distal link is inside the box [lo, hi]."""
    return np.any(np.all((corners >= lo) & (corners <= hi), axis=-1), axis=-1)


@pytest.mark.slow
def test_cost_from_a_separate_file_keeps_the_finger_out_of_a_region(tmp_path: Path) -> None:
    base = _episode()
    assert base.trace is not None
    lo, hi = (np.asarray(v) for v in base.target)
    centre = 0.5 * (lo + hi)
    corners = _distal_corners(base.trace["q_arm"])
    # The region: the half of the target volume (split at the centre in y) where the
    # default cost took the finger most.
    neg = hi.copy()
    neg[1] = centre[1]
    pos = lo.copy()
    pos[1] = centre[1]
    in_neg = _inside(corners, lo, neg).mean()
    in_pos = _inside(corners, pos, hi).mean()
    region = (lo, neg) if in_neg >= in_pos else (pos, hi)
    assert max(in_neg, in_pos) > 0.0  # with the default cost the finger goes there
    # The cost file forbids the region grown by 1 cm (density 1000 inside it).
    rlo, rhi = region[0] - 0.01, region[1] + 0.01
    (tmp_path / "forbid_region_cost.py").write_text(textwrap.dedent(f"""
        import numpy as np
        from planners.costs.base import CostFunction

        LO = np.array({rlo.tolist()})
        HI = np.array({rhi.tolist()})

        class ForbidRegion(CostFunction):
            name = "forbid_region"

            def density(self, batch):
                p = batch.distal_points
                inside = np.all((p >= LO) & (p <= HI), axis=-1).any(axis=1)
                return np.where(inside, 1000.0, 0.0)
    """))
    sys.path.insert(0, str(tmp_path))
    try:
        cost = f"{DEFAULT_COST},forbid_region_cost:ForbidRegion=1"
        r = run_episode(EpisodeConfig(object=BOX, strategy=REF, strategy_options={"cost": cost},
                                      budget=BUDGET), record=True)
    finally:
        sys.path.remove(str(tmp_path))
        sys.modules.pop("forbid_region_cost", None)
    assert r.trace is not None
    assert "forbid_region" in str(r.strategy["cost"])
    assert r.metrics["rigid_collisions"] == 0 and r.metrics["soundness_violations"] == 0
    inside = _inside(_distal_corners(r.trace["q_arm"]), *region)
    assert inside.mean() == 0.0
    stats = r.strategy["stats"]
    assert isinstance(stats, dict) and stats["paths"] >= 2
