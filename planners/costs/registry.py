"""Cost functions by name: built-ins, ``module:Class`` paths and installed entry points.

Installed packages add cost functions through the entry-point group
:data:`ENTRY_POINT_GROUP`, e.g. in their ``pyproject.toml``::

    [project.entry-points."space_sweeping.costs"]
    my_cost = "my_package.costs:MyCost"
"""

from __future__ import annotations

import importlib
from importlib.metadata import entry_points

from planners.costs.base import CostFunction
from planners.costs.clearance import Clearance
from planners.costs.frontier import Frontier
from planners.costs.narrowing import Narrowing
from planners.costs.path_length import PathLength
from planners.costs.weighted import WeightedSum
from planners.exceptions import CostSpecError, UnknownCostError

ENTRY_POINT_GROUP = "space_sweeping.costs"

_BUILTIN: dict[str, type[CostFunction]] = {
    c.name: c for c in (Clearance, Frontier, Narrowing, PathLength)
}


def _entry_points() -> dict[str, object]:
    return {ep.name: ep for ep in entry_points(group=ENTRY_POINT_GROUP)}


def available_costs() -> list[str]:
    """Names of every registered cost function (built-ins and entry points), sorted."""
    return sorted({*_BUILTIN, *_entry_points()})


def cost_class(name: str) -> type[CostFunction]:
    """The class registered as ``name``, or named by a ``module:Class`` path.

    Raises:
        UnknownCostError: nothing of that name (the message lists what is available).
    """
    if name in _BUILTIN:
        return _BUILTIN[name]
    eps = _entry_points()
    if name in eps:
        cls = eps[name].load()  # type: ignore[attr-defined]
    elif ":" in name:
        module, _, attr = name.partition(":")
        try:
            cls = getattr(importlib.import_module(module), attr)
        except (ImportError, AttributeError) as exc:
            raise UnknownCostError(name, available_costs(),
                                   f"cannot import {name}: {exc}") from exc
    else:
        raise UnknownCostError(name, available_costs(),
                               "or give module:Class, or install a package with a "
                               f"{ENTRY_POINT_GROUP!r} entry point")
    if not (isinstance(cls, type) and issubclass(cls, CostFunction)):
        raise UnknownCostError(name, available_costs(), f"{cls!r} is not a CostFunction")
    return cls


def make_cost(name: str) -> CostFunction:
    """A new instance (default arguments) of the cost function ``name``."""
    return cost_class(name)()


def parse_cost(spec: str) -> WeightedSum:
    """Build the weighted sum of a ``--cost`` string: ``"narrowing=5,frontier=1,path_length"``.

    A term without ``=w`` has weight 1.

    Raises:
        CostSpecError: empty spec, a weight that is not a finite number >= 0, or a repeat.
        UnknownCostError: an unknown name.
    """
    terms: list[tuple[float, CostFunction]] = []
    seen: set[str] = set()
    for raw in spec.split(","):
        item = raw.strip()
        if not item:
            raise CostSpecError(spec, "empty term")
        name, _, weight = item.rpartition("=") if "=" in item else (item, "", "1")
        name = name.strip()
        try:
            w = float(weight)
        except ValueError as exc:
            raise CostSpecError(spec, f"weight {weight!r} of {name!r} is not a number") from exc
        if not (w >= 0.0 and w != float("inf")):
            raise CostSpecError(spec, f"weight of {name!r} must be finite and >= 0, got {w!r}")
        if name in seen:
            raise CostSpecError(spec, f"{name!r} appears twice")
        seen.add(name)
        terms.append((w, make_cost(name)))
    return WeightedSum(terms)
