"""The cost plug-ins as an OMPL optimization objective (integral of the density).

OMPL calls :meth:`MapObjective.motionCost` from C++ for one edge at a time; the
edge is sampled at ``cost_resolution`` and all its states go to the cost function
as one batch. A Python exception cannot cross OMPL's C++ frames safely, so an error
(e.g. a cost returning NaN) is stored, the edge gets an infinite cost, the planner's
termination condition stops it, and :mod:`planners.planner` re-raises the error.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray
from ompl import base as ob

from planners.costs.base import CostContext, CostFunction, StateBatch


def state_values(state: ob.State, dim: int = 7) -> NDArray[np.float64]:
    """An OMPL RealVector state as a numpy array."""
    return np.array([state[i] for i in range(dim)])


def motion_cost(cost: CostFunction, context: CostContext, q0: NDArray[np.float64],
                q1: NDArray[np.float64], resolution: float) -> float:
    """``int c(q(s)) ds`` [cost units] along the straight motion q0 -> q1 (trapezoid rule)."""
    length = float(np.linalg.norm(q1 - q0))
    if length == 0.0:
        return 0.0
    if cost.constant_density is not None:  # e.g. path_length: no need to sample
        return length * cost.constant_density
    n = max(1, math.ceil(length / resolution))
    t = (np.arange(n + 1, dtype=np.float64) / n)[:, None]
    d = cost.checked_density(StateBatch(q0 + (q1 - q0) * t, context))
    return float(length * (d[:-1] + d[1:]).sum() / (2 * n))


def path_cost(cost: CostFunction, context: CostContext, path: NDArray[np.float64],
              resolution: float) -> float:
    """Cost of a piecewise-straight path (n, 7)."""
    return sum(motion_cost(cost, context, path[i], path[i + 1], resolution)
               for i in range(len(path) - 1))


class MapObjective(ob.OptimizationObjective):
    """OMPL objective whose motion cost integrates a :class:`CostFunction` density.

    Args:
        si: OMPL space information.
        cost: the (bound) cost function.
        context: the query's context.
        resolution: joint-space step [rad] at which edges are sampled.
        floor: a lower bound [1/rad] of the density (for the admissible heuristic).
    """

    def __init__(self, si: ob.SpaceInformation, cost: CostFunction, context: CostContext,
                 resolution: float, floor: float) -> None:
        super().__init__(si)
        self.cost = cost
        self.context = context
        self.resolution = resolution
        self.floor = floor
        self.error: BaseException | None = None
        self.calls = 0

    def stateCost(self, s: ob.State) -> ob.Cost:
        """Unused by integral objectives; the identity cost."""
        return self.identityCost()

    def motionCost(self, s1: ob.State, s2: ob.State) -> ob.Cost:
        """Integral of the density along the straight motion s1 -> s2."""
        if self.error is not None:
            return self.infiniteCost()
        self.calls += 1
        try:
            return ob.Cost(motion_cost(self.cost, self.context, state_values(s1),
                                       state_values(s2), self.resolution))
        except Exception as exc:  # re-raised by the planner after OMPL returns
            self.error = exc
            return self.infiniteCost()

    def motionCostHeuristic(self, s1: ob.State, s2: ob.State) -> ob.Cost:
        """Admissible: ``floor`` times the joint-space distance."""
        return ob.Cost(self.floor * float(np.linalg.norm(state_values(s1) - state_values(s2))))
