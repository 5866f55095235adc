"""Must hold for every planner: endpoints, validity at the resolution, seeded."""

import subprocess
import sys
import time

import numpy as np
import pytest

from planners.algorithms import PLANNERS, available_planners
from planners.costs import parse_cost
from planners.exceptions import InvalidStateError, NoValidGoalError, UnknownPlannerError
from planners.planner import PlannerOptions

BUDGET = 0.4
#: termination checks per query where planners' results are compared
COMPARE_CHECKS = 100


@pytest.mark.parametrize("name", available_planners())
def test_every_planner_returns_a_valid_path(planner, scene, checker, start, goals, name):
    r = planner.plan(scene, start, goals, options=PlannerOptions(planner=name,
                                                                 time_budget=BUDGET))
    assert r.found, dict(r.extras)
    assert r.planner == name
    np.testing.assert_array_equal(r.path[0], start)
    assert any(np.array_equal(r.path[-1], g) for g in goals)
    assert np.array_equal(r.path[-1], goals[r.goal_index])
    assert checker.check_states(r.path).all()  # every returned state
    assert checker.check_path(r.path)  # every motion, at the stated resolution
    assert r.cost >= np.linalg.norm(r.path[-1] - r.path[0]) - 1e-9
    assert r.planning_time <= BUDGET + 0.5


@pytest.mark.parametrize("name", [s.name for s in PLANNERS.registered() if s.load().optimizing])
def test_optimizing_planners_no_worse_than_feasibility(planner, scene, start, goals, name):
    # a fixed amount of work (termination checks), not wall time: under a loaded CPU
    # 0.4 s was once too little for informed_rrtstar to find any path; 100 checks take
    # 0.15-0.35 s idle here and the time budget is only a backstop
    costs = {}
    for p in ("rrtconnect", name):
        r = planner.plan(scene, start, goals, options=PlannerOptions(
            planner=p, time_budget=30.0, max_checks=COMPARE_CHECKS))
        assert r.found
        costs[p] = r.cost
    assert costs[name] <= costs["rrtconnect"] + 1e-9, costs


def test_weighted_cost_with_an_optimizing_planner(planner, scene, checker, start, goals):
    r = planner.plan(scene, start, goals, cost=parse_cost("narrowing=5,frontier=1,path_length=1"),
                     options=PlannerOptions(planner="bitstar", time_budget=BUDGET))
    assert r.found and checker.check_path(r.path)
    assert r.extras["cost"] == "narrowing=5,frontier=1,path_length=1"


def test_unknown_planner_lists_the_available_ones():
    with pytest.raises(UnknownPlannerError) as err:
        PlannerOptions(planner="prm")
    for name in available_planners():
        assert name in str(err.value)


def test_plain_rrt_is_refused_with_the_reason():
    with pytest.raises(UnknownPlannerError, match="ignores optimization objectives"):
        PlannerOptions(planner="RRT")


@pytest.mark.parametrize("alias", ["RRT*", "RRTstar", "BIT*", "InformedRRT*", "RRT-Connect"])
def test_aliases(alias):
    PlannerOptions(planner=alias)


def test_invalid_start_fails_fast(planner, scene, goals):
    t = time.perf_counter()
    with pytest.raises(InvalidStateError, match="start state") as err:
        planner.plan(scene, np.full(7, 10.0), goals)
    assert err.value.role == "start" and "outside their limits" in err.value.reasons[0]
    assert time.perf_counter() - t < 1.0


def test_no_valid_goal(planner, scene, start):
    with pytest.raises(NoValidGoalError):
        planner.plan(scene, start, np.full((2, 7), 10.0))


_SCRIPT = """
import numpy as np
from planners.bench import bench_start
from planners.goals import GoalOptions, goal_configurations
from planners.planner import JointSpacePlanner, PlannerOptions
from planners.testing import DenseMapView
p = JointSpacePlanner(); v = DenseMapView.object_scene(); c = p.checker(v); s = bench_start(p)
g = goal_configurations(p.kinematics, c, s, GoalOptions(seed=3)).q
r = p.plan(v, s, g, options=PlannerOptions(planner="rrtconnect", seed=7, time_budget=5.0))
print(r.extras["ompl_seed"], np.round(r.path, 12).tobytes().hex())
"""


@pytest.mark.slow
def test_same_seed_same_path_in_a_fresh_process():
    runs = [subprocess.run([sys.executable, "-c", _SCRIPT], capture_output=True, text=True,
                           check=True).stdout.split()[-2:] for _ in range(2)]
    assert runs[0] == runs[1]
    assert runs[0][0] == "7"


@pytest.mark.slow
def test_an_optimizing_query_capped_by_checks_repeats_in_a_fresh_process():
    """RRT* would use its whole wall-clock budget; capped by checks, it repeats exactly."""
    script = _SCRIPT.replace(
        'PlannerOptions(planner="rrtconnect", seed=7, time_budget=5.0)',
        'PlannerOptions(planner="rrtstar", seed=7, time_budget=30.0, max_checks=300)')
    assert "max_checks=300" in script
    runs = [subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                           check=True).stdout.split()[-2:] for _ in range(2)]
    assert runs[0] == runs[1] and len(runs[0][1]) > 0


def test_max_checks_is_validated():
    from planners.exceptions import OptionsError

    for bad in (0, -3, 2.5):
        with pytest.raises(OptionsError):
            PlannerOptions(max_checks=bad)  # type: ignore[arg-type]
