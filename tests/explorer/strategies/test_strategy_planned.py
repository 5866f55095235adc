"""The ``planned`` strategy: safety properties on short episodes, goals, and a cost plug-in.

What holds for determinism: candidates and IK are seeded from the episode's generator;
OMPL's own random numbers are seeded once per process and each query ends after a fixed
number of iterations, so an episode repeats byte for byte in a fresh process (tested
through `explorer run`), but not as the second episode of one process. Other tests
assert properties, never paths.
"""

from __future__ import annotations

import itertools
import sys
import textwrap
from functools import cache
from pathlib import Path

import numpy as np
import pytest

from explorer.evaluation.episodes import EpisodeResult, run_episode
from explorer.runtime.config import EpisodeConfig
from explorer.strategies import make_strategy
from explorer.strategies.layouts import refined_layout
from explorer.strategies.planned import DEFAULT_COST, PlannedStrategy
from explorer.strategies.sites import Variant
from planners.exceptions import UnknownPlannerError
from robots.finger import FingerSpec
from robots.kinematics import FingerArmKinematics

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


def _ready_strategy() -> PlannedStrategy:
    """A planned strategy reset on the default box's episode (no simulation stepped)."""
    from explorer.runtime.episode import EpisodeRuntime

    s = PlannedStrategy()
    rt = EpisodeRuntime(EpisodeConfig(object=BOX, strategy=REF, budget=1.0))
    try:
        s.reset(rt.context, rt.first)
    finally:
        rt.close()
    return s


def test_follow_up_sites_lie_on_the_tangent_plane_and_face_the_surface() -> None:
    s = _ready_strategy()
    c = np.array([0.53, 0.0, 0.05])
    sites = s._sites_around(c, np.array([1.0, 0.0, 0.0]))  # a face looking +x
    assert len(sites) == 4
    for site in sites:
        assert np.allclose(site.d, [-1.0, 0.0, 0.0]) and not site.top
        assert abs(site.p[0] - c[0]) < 1e-12  # on the tangent plane
        assert np.linalg.norm(site.p - c) == pytest.approx(s.options.follow_step)
    top = s._sites_around(np.array([0.5, 0.0, 0.08]), np.array([0.0, 0.0, 1.0]))
    assert len(top) == 4 and all(t.top and np.allclose(t.d, [0, 0, -1]) for t in top)
    assert s._sites_around(c, np.array([0.0, 0.0, -1.0])) == []  # facing down: unreachable
    s._visited.append(c + s.options.follow_step * np.array([0.0, 1.0, 0.0]))
    assert len(s._sites_around(c, np.array([1.0, 0.0, 0.0]))) == 3  # a visited one is skipped


def test_a_prior_run_out_is_laid_out_again_denser_without_repeating_a_site() -> None:
    s = _ready_strategy()
    o = s.options
    assert refined_layout(o, 0) is o
    dense = refined_layout(o, 1)
    assert dense.top_grid == (o.top_grid[0] + 2, o.top_grid[1] + 2)
    assert dense.side_columns == o.side_columns + 2
    assert len(dense.side_levels) == len(o.side_levels) + 2
    first = len(s._sites_list)
    s._prior = []  # every site of the first layout tried
    for level in range(1, o.refine + 1):
        before = len(s._sites_list)
        assert s._refine()
        assert s.stats["refined"] == level
        assert s._prior == list(range(before, len(s._sites_list)))
        s._prior = []
    assert not s._refine()  # ``refine`` levels, and no more
    assert len(s._sites_list) > 3 * first
    ps = np.array([site.p for site in s._sites_list])
    gaps = np.linalg.norm(ps[:, None] - ps[None], axis=2) + np.eye(len(ps))
    assert gaps.min() >= 0.5 * o.lane_spacing  # no new site on top of an earlier one


def test_the_cost_plug_in_ranks_the_probes() -> None:
    """Scores are the cost integrated along each probe's motion: a forbidding cost flips them."""
    from explorer.map.voxel_map import VoxelMap
    from explorer.runtime.planning_view import SweeperMapView
    from explorer.sweeping.sweeper import Sweeper
    from planners.costs import parse_cost

    s = _ready_strategy()
    vmap = VoxelMap.from_bounds(s._ctx.target_lo, s._ctx.target_hi, 0.002)
    sw = Sweeper(vmap, dict(s._ctx.finger.shapes), list(s._ctx.finger.SENSING_LINKS))
    s._view, s._sweeper = SweeperMapView(sw), sw
    plans = [p for p in (s.probes.plan_probe(site, Variant(0.0, 0.0)) for site in s._sites_list)
             if p is not None]
    assert len(plans) >= 2
    ctx = s._cost_context()
    base = [s._score(ctx, p) for p in plans]
    assert all(np.isfinite(base)) and all(b >= 0 for b in base)
    # a cost that charges states whose distal link dips below a height some probes reach
    import planners.costs as costs_mod
    from planners.costs.base import StateBatch

    def lowest(p):  # over the motion the score integrates, densely
        q = np.concatenate([s.probes.q_ref[None, :], *(w.waypoints for w in p)])
        dense = [a + (b - a) * t for a, b in itertools.pairwise(q)
                 for t in np.linspace(0.0, 1.0, 1 + int(np.ceil(np.abs(b - a).max() / 0.01)))]
        return float(StateBatch(np.asarray(dense), ctx).distal_points[..., 2].min())

    # the threshold in the widest gap between the probes' lowest points: some dip well
    # below it, the others stay well above
    z = np.sort([lowest(p) for p in plans])
    k = int(np.argmax(np.diff(z)))
    z_thr = float(0.5 * (z[k] + z[k + 1]))

    class Low(costs_mod.CostFunction):
        name = "low"

        def density(self, batch):
            return np.where((batch.distal_points[..., 2] < z_thr).any(axis=1), 100.0, 0.0)

    s.cost = parse_cost("path_length=1")
    plain = [s._score(ctx, p) for p in plans]
    s.cost = costs_mod.WeightedSum([(1.0, parse_cost("path_length=1")), (1.0, Low())])
    charged = [s._score(ctx, p) for p in plans]
    lows = [i for i, p in enumerate(plans) if lowest(p) < z_thr]
    assert lows and len(lows) < len(plans)
    for i in range(len(plans)):
        if i in lows:
            assert charged[i] > plain[i] + 1.0
        assert charged[i] >= plain[i] - 1e-9
    assert int(np.argmin(charged)) not in lows  # the choice avoids the charged region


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


@pytest.mark.slow
def test_the_default_run_repeats_byte_for_byte_from_its_seed(tmp_path: Path) -> None:
    """`explorer run` (planned, OMPL included) twice in fresh processes: the same map.npz."""
    import subprocess

    outs = [tmp_path / "a", tmp_path / "b"]
    for out in outs:
        subprocess.run([sys.executable, "-m", "explorer.cli", "run", "--budget", "12",
                        "--seed", "2", "--quiet", "--out", str(out)],
                       check=True, capture_output=True, text=True)  # fmt: skip
    a, b = ((o / "map.npz").read_bytes() for o in outs)
    assert a == b
    import json

    ep = json.loads((outs[0] / "episode.json").read_text())
    assert ep["config"]["strategy"] == "planned"
    assert ep["strategy"]["stats"]["ompl_paths"] >= 1  # OMPL planned some of it


@pytest.mark.slow
def test_a_small_sphere_gives_a_sound_map() -> None:
    """A 25 mm sphere (not one of the shipped shapes): the map stays sound.

    With the object's exact box known, a side probe here met the sphere's upper flank
    with the tip edge and sank 1.1 mm in unsensed (4 unsound voxels without the tip
    margin). The probes now start from the target volume and that motion no longer
    happens; how far a link sinks is measured by ``explorer bench sinking``.
    """
    sphere = {"kind": "sphere", "radius": 0.025}
    result = run_episode(EpisodeConfig(object=sphere, strategy="planned", budget=40.0))
    m = result.metrics
    assert result.tip_margin == pytest.approx(0.0003)  # the blind-sinking bound less margin
    assert m["soundness_violations"] == 0
    assert m["rigid_collisions"] == 0
