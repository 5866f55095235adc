"""OMPL planning in the arm's joint space under the voxel map, with cost plug-ins and goals.

Imports nothing from :mod:`explorer`: the map is seen through :class:`MapView`. The names
below load on first use, so importing a light module (``planners.plugins``) stays light.
"""

from typing import TYPE_CHECKING

from planners.plugins import lazy_exports

if TYPE_CHECKING:
    from planners.algorithms import PLANNERS, algorithm, available_planners
    from planners.bench import bench_planning
    from planners.clearance import BoxClearance
    from planners.costs import (
        CostFunction,
        WeightedSum,
        available_costs,
        cost_class,
        make_cost,
        parse_cost,
    )
    from planners.costs.check import check_cost
    from planners.costs.registry import COSTS
    from planners.exceptions import (
        CostCheckError,
        CostSpecError,
        CostValueError,
        InvalidStateError,
        MapViewError,
        NoValidGoalError,
        OptionsError,
        PlannersError,
        UnknownCostError,
        UnknownNameError,
        UnknownPlannerError,
    )
    from planners.geometry import ArmGeometry
    from planners.goals import (
        FingerPose,
        GoalOptions,
        GoalSet,
        candidate_poses,
        goal_configurations,
    )
    from planners.map_view import MapSnapshot, MapView
    from planners.planner import JointSpacePlanner, PlannerOptions, PlanResult
    from planners.plugins import Registry, UnknownPluginError
    from planners.timing import time_parametrize
    from planners.validity import ValidityChecker, ValidityOptions

__all__ = [
    "COSTS",
    "PLANNERS",
    "ArmGeometry",
    "BoxClearance",
    "CostCheckError",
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
    "Registry",
    "UnknownCostError",
    "UnknownNameError",
    "UnknownPlannerError",
    "UnknownPluginError",
    "ValidityChecker",
    "ValidityOptions",
    "WeightedSum",
    "algorithm",
    "available_costs",
    "available_planners",
    "bench_planning",
    "candidate_poses",
    "check_cost",
    "cost_class",
    "goal_configurations",
    "make_cost",
    "parse_cost",
    "time_parametrize",
]

__getattr__, __dir__ = lazy_exports(__name__, {
    "COSTS": "planners.costs.registry:COSTS",
    "PLANNERS": "planners.algorithms:PLANNERS",
    "ArmGeometry": "planners.geometry:ArmGeometry",
    "BoxClearance": "planners.clearance:BoxClearance",
    "CostCheckError": "planners.exceptions:CostCheckError",
    "CostFunction": "planners.costs:CostFunction",
    "CostSpecError": "planners.exceptions:CostSpecError",
    "CostValueError": "planners.exceptions:CostValueError",
    "FingerPose": "planners.goals:FingerPose",
    "GoalOptions": "planners.goals:GoalOptions",
    "GoalSet": "planners.goals:GoalSet",
    "InvalidStateError": "planners.exceptions:InvalidStateError",
    "JointSpacePlanner": "planners.planner:JointSpacePlanner",
    "MapSnapshot": "planners.map_view:MapSnapshot",
    "MapView": "planners.map_view:MapView",
    "MapViewError": "planners.exceptions:MapViewError",
    "NoValidGoalError": "planners.exceptions:NoValidGoalError",
    "OptionsError": "planners.exceptions:OptionsError",
    "PlanResult": "planners.planner:PlanResult",
    "PlannerOptions": "planners.planner:PlannerOptions",
    "PlannersError": "planners.exceptions:PlannersError",
    "Registry": "planners.plugins:Registry",
    "UnknownCostError": "planners.exceptions:UnknownCostError",
    "UnknownNameError": "planners.exceptions:UnknownNameError",
    "UnknownPlannerError": "planners.exceptions:UnknownPlannerError",
    "UnknownPluginError": "planners.plugins:UnknownPluginError",
    "ValidityChecker": "planners.validity:ValidityChecker",
    "ValidityOptions": "planners.validity:ValidityOptions",
    "WeightedSum": "planners.costs:WeightedSum",
    "algorithm": "planners.algorithms:algorithm",
    "available_costs": "planners.costs:available_costs",
    "available_planners": "planners.algorithms:available_planners",
    "bench_planning": "planners.bench:bench_planning",
    "candidate_poses": "planners.goals:candidate_poses",
    "check_cost": "planners.costs.check:check_cost",
    "cost_class": "planners.costs:cost_class",
    "goal_configurations": "planners.goals:goal_configurations",
    "make_cost": "planners.costs:make_cost",
    "parse_cost": "planners.costs:parse_cost",
    "time_parametrize": "planners.timing:time_parametrize",
})
