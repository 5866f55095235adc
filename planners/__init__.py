"""OMPL planning in the arm's joint space under the voxel map, with cost plug-ins and goals.

Imports nothing from :mod:`explorer`: the map is seen through :class:`MapView`.
"""

from planners.algorithms import available_planners
from planners.bench import bench_planning
from planners.costs import (
    CostFunction,
    WeightedSum,
    available_costs,
    check_cost,
    make_cost,
    parse_cost,
)
from planners.exceptions import (
    CostSpecError,
    CostValueError,
    InvalidStateError,
    MapViewError,
    NoValidGoalError,
    OptionsError,
    PlannersError,
    UnknownCostError,
    UnknownPlannerError,
)
from planners.geometry import ArmGeometry
from planners.goals import FingerPose, GoalOptions, GoalSet, candidate_poses, goal_configurations
from planners.map_view import MapSnapshot, MapView
from planners.planner import JointSpacePlanner, PlannerOptions, PlanResult
from planners.timing import time_parametrize
from planners.validity import ValidityChecker, ValidityOptions

__all__ = [
    "ArmGeometry",
    "CostFunction",
    "CostSpecError",
    "CostValueError",
    "FingerPose",
    "GoalOptions",
    "GoalSet",
    "InvalidStateError",
    "JointSpacePlanner",
    "MapSnapshot",
    "MapView",
    "MapViewError",
    "NoValidGoalError",
    "OptionsError",
    "PlanResult",
    "PlannerOptions",
    "PlannersError",
    "UnknownCostError",
    "UnknownPlannerError",
    "ValidityChecker",
    "ValidityOptions",
    "WeightedSum",
    "available_costs",
    "available_planners",
    "bench_planning",
    "candidate_poses",
    "check_cost",
    "goal_configurations",
    "make_cost",
    "parse_cost",
    "time_parametrize",
]
