"""Joint-space planning for the arm under the voxel map, with OMPL.

One :class:`JointSpacePlanner` per robot (it precomputes the arm's covers); one
:meth:`JointSpacePlanner.plan` call per query: it freezes the map, builds the
validity checker and the objective, checks the start and the goals, runs the
chosen OMPL planner within the time budget and returns a :class:`PlanResult`.

Seeding: OMPL draws every planner's random numbers from one process-wide seed
generator that ``ompl.util.RNG.setSeed`` may set only before the first random
number is drawn. The first query of a process sets it from ``options.seed``; the
same sequence of queries with the same seed in a fresh process then gives the same
paths (for optimizing planners, up to where the wall-clock budget cuts them off).
``PlanResult.extras["ompl_seed"]`` records the seed in force.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from ompl import base as ob
from ompl import util as ou

from planners.algorithms import DEFAULT, algorithm
from planners.costs.base import CostContext, CostFunction
from planners.costs.path_length import PathLength
from planners.costs.weighted import WeightedSum
from planners.exceptions import InvalidStateError, NoValidGoalError, OptionsError
from planners.geometry import ArmGeometry
from planners.map_view import MapSnapshot, MapView
from planners.objective import MapObjective, path_cost, state_values
from planners.validity import ValidityChecker, ValidityOptions
from robots.kinematics import FingerArmKinematics

ou.setLogLevel(ou.LOG_ERROR)
_SEED: dict[str, int] = {}


def _seed_ompl(seed: int) -> int:
    """Set OMPL's process-wide seed once (OMPL refuses later changes); the seed in force."""
    if "seed" not in _SEED:
        ou.RNG.setSeed(int(seed))
        _SEED["seed"] = int(ou.RNG.getSeed())
    return _SEED["seed"]


@dataclass(frozen=True)
class PlannerOptions:
    """Options of one planning query.

    Attributes:
        planner: OMPL planner name (see :func:`planners.algorithms.available_planners`).
        time_budget: wall-clock planning time [s]; optimizing planners use all of it,
            RRTConnect stops at its first solution.
        seed: seed of OMPL's random numbers, >= 1 (OMPL ignores 0; see the module doc).
        cost_resolution: joint-space step [rad] at which edge costs are sampled.
        goal_threshold: distance [rad] within which a state counts as a goal.
        range: longest edge [rad] the planner adds (None: OMPL's default).
        validity: map, table and self-collision checking options.
        max_checks: optional cap on how often the planner asks whether to stop (about
            once per iteration). A query that ends on this cap, not on the clock, is
            repeatable: with the same process-wide seed and the same queries before
            it, it returns the same path. ``time_budget`` stays a backstop.
    """

    planner: str = DEFAULT
    time_budget: float = 0.5
    seed: int = 1
    cost_resolution: float = 0.05
    goal_threshold: float = 1e-3
    range: float | None = 1.0
    validity: ValidityOptions = field(default_factory=ValidityOptions)
    max_checks: int | None = None

    def __post_init__(self) -> None:
        algorithm(self.planner)  # unknown names fail here, listing the available ones
        for name in ("time_budget", "cost_resolution", "goal_threshold"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0.0):
                raise OptionsError(name, v, "a positive finite number")
        if not (isinstance(self.seed, int) and self.seed >= 1):
            raise OptionsError("seed", self.seed, "an integer >= 1")
        if self.range is not None and not self.range > 0.0:
            raise OptionsError("range", self.range, "None or > 0 [rad]")
        if self.max_checks is not None and not (
                isinstance(self.max_checks, int) and self.max_checks >= 1):
            raise OptionsError("max_checks", self.max_checks, "None or an integer >= 1")


@dataclass(frozen=True, eq=False)
class PlanResult:
    """Outcome of a query.

    Attributes:
        found: an exact solution reached a goal.
        path: waypoints (n, 7) [rad], start first and a goal last (empty when not found).
        cost: the objective's cost of ``path`` (inf when not found).
        planning_time: wall-clock time [s] spent in the OMPL planner.
        planner: canonical planner name.
        goal_index: index of the goal reached in the list given (-1 when not found).
        extras: details (``ompl_seed``, ``status``, ``checked_states``, ``cost_calls``,
            ``setup_time``, ``valid_goals``, ``cost``).
    """

    found: bool
    path: NDArray[np.float64]
    cost: float
    planning_time: float
    planner: str
    goal_index: int
    extras: MappingProxyType[str, Any]

    def check(self, checker: ValidityChecker) -> bool:
        """Whether the path is valid, motion by motion, under ``checker``."""
        return (not self.found) or checker.check_path(self.path)


class _Validator(ob.MotionValidator):
    def __init__(self, si: ob.SpaceInformation, checker: ValidityChecker) -> None:
        super().__init__(si)
        self.checker = checker

    def checkMotion(self, s1: ob.State, s2: ob.State, *rest: Any) -> bool:
        return self.checker.check_motion(state_values(s1), state_values(s2))


class JointSpacePlanner:
    """Plans arm motions in joint space under a map.

    Args:
        kinematics: the robot (default: the default finger on the Panda).
        geometry: precomputed covers (default: built from ``kinematics``).
    """

    def __init__(self, kinematics: FingerArmKinematics | None = None,
                 geometry: ArmGeometry | None = None) -> None:
        self.kinematics = FingerArmKinematics() if kinematics is None else kinematics
        self.geometry = ArmGeometry(self.kinematics) if geometry is None else geometry
        self._last_checker: ValidityChecker | None = None

    def checker(self, view: MapView | MapSnapshot,
                options: ValidityOptions | None = None) -> ValidityChecker:
        """The validity checker of a map (freezes it).

        A snapshot is read-only, so the checker of the last snapshot and options
        asked for is kept and given again: a caller that scores with a checker and
        then plans on the same snapshot builds its distance fields once.
        """
        snap = view if isinstance(view, MapSnapshot) else MapSnapshot.of(view)
        opts = ValidityOptions() if options is None else options
        last = self._last_checker
        if last is not None and last.snapshot is snap and last.options == opts:
            return last
        self._last_checker = ValidityChecker(self.geometry, snap, opts)
        return self._last_checker

    def plan(self, view: MapView | MapSnapshot, start: ArrayLike, goals: ArrayLike,
             cost: CostFunction | None = None, options: PlannerOptions | None = None
             ) -> PlanResult:
        """Plan from ``start`` (7,) to any of ``goals`` (k, 7) [rad] under the map.

        Args:
            view: the map (frozen for the query).
            start: arm configuration [rad]; must be valid.
            goals: candidate goal configurations; invalid ones are dropped.
            cost: the objective (default: ``path_length``).
            options: planner, budget, seed, resolutions.

        Raises:
            InvalidStateError: the start is invalid (the reasons say why).
            NoValidGoalError: no goal is valid.
            CostValueError: the cost function returned NaN, inf or a negative value.
        """
        opts = PlannerOptions() if options is None else options
        t0 = time.perf_counter()
        algo = algorithm(opts.planner)
        check = self.checker(view, opts.validity)
        checked_before = check.checked_states
        q0 = np.asarray(start, dtype=np.float64).reshape(7)
        if not check.is_valid(q0):
            raise InvalidStateError("start", q0, check.explain(q0))
        G = np.asarray(goals, dtype=np.float64).reshape(-1, 7)
        ok = check.check_states(G) if len(G) else np.zeros(0, bool)
        if not ok.any():
            raise NoValidGoalError(len(G), [r for g in G[:3] for r in check.explain(g)])
        valid_goals = np.flatnonzero(ok)
        cost_fn = PathLength() if cost is None else cost
        context = CostContext.of(check)
        cost_fn.bind(context)
        floor = cost_fn.floor if isinstance(cost_fn, WeightedSum) else cost_fn.lower_bound

        seed = _seed_ompl(opts.seed)
        space = ob.RealVectorStateSpace(7)
        bounds = ob.RealVectorBounds(7)
        for i in range(7):
            bounds.setLow(i, float(self.geometry.lower[i]))
            bounds.setHigh(i, float(self.geometry.upper[i]))
        space.setBounds(bounds)
        si = ob.SpaceInformation(space)
        si.setStateValidityChecker(lambda s: check.is_valid(state_values(s)))
        validator = _Validator(si, check)
        si.setMotionValidator(validator)
        si.setup()
        pdef = ob.ProblemDefinition(si)
        s = space.allocState()
        for i in range(7):
            s[i] = float(q0[i])
        pdef.addStartState(s)
        goal = ob.GoalStates(si)
        goal.setThreshold(opts.goal_threshold)
        kept = []
        for k in valid_goals:
            g = space.allocState()
            for i in range(7):
                g[i] = float(G[k, i])
            goal.addState(g)
            kept.append(g)
        pdef.setGoal(goal)
        objective = MapObjective(si, cost_fn, context, opts.cost_resolution, floor)
        pdef.setOptimizationObjective(objective)
        planner = algo.make(si)
        if opts.range is not None and hasattr(planner, "setRange"):
            planner.setRange(opts.range)
        planner.setProblemDefinition(pdef)
        planner.setup()
        setup_time = time.perf_counter() - t0

        deadline = time.perf_counter() + opts.time_budget
        checks = [0]
        cap = opts.max_checks

        def stop() -> bool:
            checks[0] += 1
            return (objective.error is not None or time.perf_counter() >= deadline
                    or (cap is not None and checks[0] > cap))

        ptc = ob.PlannerTerminationCondition(stop)
        t1 = time.perf_counter()
        status = planner.solve(ptc)
        planning_time = time.perf_counter() - t1
        if objective.error is not None:
            raise objective.error
        found = bool(pdef.hasExactSolution())
        path = np.zeros((0, 7))
        goal_index = -1
        fallback = False
        if found:
            sol = pdef.getSolutionPath()
            path = np.array([state_values(sol.getState(i)) for i in range(sol.getStateCount())])
            if not np.allclose(path[0], q0, atol=1e-9):
                # AORRTC (OMPL 2.0.1) returns [goal, goal] when start and goal connect
                # directly ("Zero-length path found"): use that direct motion if valid.
                direct = [k for k in valid_goals if check.check_motion(q0, G[k])]
                found = fallback = bool(direct)
                path = np.array([q0, G[direct[0]]]) if direct else np.zeros((0, 7))
        if found:
            d = np.linalg.norm(G[valid_goals] - path[-1], axis=1)
            goal_index = int(valid_goals[int(np.argmin(d))])
            path[-1] = G[goal_index]  # exactly the goal, not within the threshold
        value = path_cost(cost_fn, context, path, opts.cost_resolution) if found else math.inf
        extras = {
            "ompl_seed": seed, "status": str(status),
            "checked_states": check.checked_states - checked_before,
            "cost_calls": objective.calls, "setup_time": setup_time,
            "valid_goals": len(valid_goals), "cost": cost_fn.describe(),
            "direct_fallback": fallback, "termination_checks": checks[0],
        }
        return PlanResult(found, path, value, planning_time, algo.name, goal_index,
                          MappingProxyType(extras))
