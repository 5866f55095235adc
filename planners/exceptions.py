"""Exceptions raised by :mod:`planners`; each carries the values that explain it."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from planners.plugins import PluginCheckError, UnknownPluginError


class PlannersError(Exception):
    """Root of every error raised by :mod:`planners`."""


class UnknownNameError(PlannersError, UnknownPluginError):
    """A planner or cost function was asked for by a name nobody registered.

    The message lists the available names and the closest one
    (:class:`planners.plugins.UnknownPluginError`, which strategies share).

    Attributes:
        kind: what was looked up ("planner", "cost function").
        name: the unknown name.
        available: the names that would have worked, sorted.
        suggestion: the closest available name, or None.
        hint: extra advice (how to install or spell one).
    """

    def __init__(self, kind: str, name: str, available: Sequence[str], hint: str = "") -> None:
        UnknownPluginError.__init__(self, kind, name, available, hint)


class UnknownPlannerError(UnknownNameError):
    """No planner of that name (plain RRT is refused on purpose: it ignores objectives)."""

    def __init__(self, name: str, available: Sequence[str], hint: str = "") -> None:
        super().__init__("planner", name, available, hint)


class UnknownCostError(UnknownNameError):
    """No cost function of that name, ``module:Class`` path or entry point."""

    def __init__(self, name: str, available: Sequence[str], hint: str = "") -> None:
        super().__init__("cost function", name, available, hint)


class CostCheckError(PlannersError, PluginCheckError):
    """A cost function failed :func:`planners.costs.check_cost` (every problem listed)."""


class CostSpecError(PlannersError, ValueError):
    """A ``--cost`` string such as ``narrowing=5,path_length=1`` cannot be parsed.

    Attributes:
        spec: the string given.
        reason: what is wrong with it.
    """

    def __init__(self, spec: str, reason: str) -> None:
        self.spec = spec
        self.reason = reason
        super().__init__(f"bad cost specification {spec!r}: {reason}")


class CostValueError(PlannersError, ValueError):
    """A cost function returned NaN, an infinite or a negative value.

    Attributes:
        cost: the cost function's name.
        value: the first offending value.
        q: the arm configuration (7,) [rad] it was evaluated at.
    """

    def __init__(self, cost: str, value: float, q: NDArray[np.float64]) -> None:
        self.cost = cost
        self.value = float(value)
        self.q = np.array(q, dtype=np.float64)
        super().__init__(
            f"cost function {cost!r} returned {self.value!r} (must be finite and >= 0) "
            f"at q = {np.round(self.q, 4).tolist()}"
        )


class InvalidStateError(PlannersError, ValueError):
    """A start or goal configuration is invalid under the map, the limits or collisions.

    Attributes:
        role: "start" or "goal".
        q: the configuration (7,) [rad].
        reasons: why it is invalid (e.g. ``"panda_link7 in a non-Empty voxel"``).
    """

    def __init__(self, role: str, q: NDArray[np.float64], reasons: Sequence[str]) -> None:
        self.role = role
        self.q = np.array(q, dtype=np.float64)
        self.reasons = tuple(reasons)
        super().__init__(
            f"{role} state q = {np.round(self.q, 4).tolist()} is invalid: "
            + "; ".join(self.reasons)
        )


class NoValidGoalError(PlannersError):
    """Every goal configuration offered is invalid (or none was offered).

    Attributes:
        count: how many goals were offered.
        reasons: the reasons of the first few rejected goals.
    """

    def __init__(self, count: int, reasons: Sequence[str]) -> None:
        self.count = count
        self.reasons = tuple(reasons)
        detail = "; ".join(self.reasons[:3]) if self.reasons else "no goal was given"
        super().__init__(f"none of {count} goal configurations is valid: {detail}")


class MapViewError(PlannersError, ValueError):
    """A map view does not describe a usable voxel grid.

    Attributes:
        reason: what is wrong.
    """

    def __init__(self, reason: str) -> None:
        self.reason = reason
        super().__init__(f"unusable map view: {reason}")


class OptionsError(PlannersError, ValueError):
    """An option is out of its valid range.

    Attributes:
        name: the option.
        value: the value given.
    """

    def __init__(self, name: str, value: object, expected: str) -> None:
        self.name = name
        self.value = value
        super().__init__(f"option {name} = {value!r}: expected {expected}")
