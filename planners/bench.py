"""Benchmark: planning time per query on a representative map (for ``explorer bench planning``)."""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from planners.costs.registry import parse_cost
from planners.geometry import READY_Q
from planners.goals import GoalOptions, goal_configurations
from planners.planner import JointSpacePlanner, PlannerOptions
from planners.testing import DenseMapView


def bench_start(planner: JointSpacePlanner) -> np.ndarray:
    """The benchmark's start: the distal link pointing down 0.15 m above the object."""
    T = np.eye(4)
    T[:3, :3] = np.diag([1.0, -1.0, -1.0])
    T[:3, 3] = [0.5, 0.0, 0.15]
    return planner.kinematics.ik(planner.kinematics.spec.DISTAL, T, READY_Q).q


def bench_planning(queries: int = 10, planner: str = "rrtstar", cost: str = "path_length",
                   time_budget: float = 0.5, resolution: float = 0.005, seed: int = 1
                   ) -> dict[str, Any]:
    """Median planning time [s] per query on :meth:`DenseMapView.object_scene`.

    Each query plans from the start above the object to the goal configurations that
    :func:`planners.goals.goal_configurations` finds for the scene's open contact set
    and frontier (a different goal seed per query).

    Returns:
        ``{"planner", "cost", "queries", "found", "planning_time_p50_s",
        "planning_time_max_s", "goal_time_p50_s", "cost_p50", "time_budget_s"}``.
    """
    jp = JointSpacePlanner()
    view = DenseMapView.object_scene(resolution)
    checker = jp.checker(view)
    start = bench_start(jp)
    spec = parse_cost(cost)
    times, goal_times, costs, found = [], [], [], 0
    for k in range(queries):
        t0 = time.perf_counter()
        goals = goal_configurations(jp.kinematics, checker, start, GoalOptions(seed=seed + k))
        goal_times.append(time.perf_counter() - t0)
        if len(goals.q) == 0:
            continue
        r = jp.plan(checker.snapshot, start, goals.q, cost=spec,
                    options=PlannerOptions(planner=planner, time_budget=time_budget,
                                           seed=seed))
        times.append(r.planning_time)
        if r.found:
            found += 1
            costs.append(r.cost)
    return {
        "planner": planner, "cost": cost, "queries": queries, "found": found,
        "planning_time_p50_s": float(np.median(times)) if times else None,
        "planning_time_max_s": float(np.max(times)) if times else None,
        "goal_time_p50_s": float(np.median(goal_times)),
        "cost_p50": float(np.median(costs)) if costs else None,
        "time_budget_s": time_budget,
    }
