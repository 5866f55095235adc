"""Cost functions by name (:data:`COSTS`): built-ins, ``module:Class`` paths and entry points.

Installed packages add cost functions through the entry-point group
:data:`ENTRY_POINT_GROUP`, e.g. in their ``pyproject.toml``::

    [project.entry-points."space_sweeping.costs"]
    my_cost = "my_package.costs:MyCost"
"""

from __future__ import annotations

from planners.costs.base import CostFunction
from planners.costs.clearance import Clearance
from planners.costs.frontier import Frontier
from planners.costs.narrowing import Narrowing
from planners.costs.path_length import PathLength
from planners.costs.weighted import WeightedSum
from planners.exceptions import CostSpecError, UnknownCostError
from planners.plugins import Registry, subclass_of

ENTRY_POINT_GROUP = "space_sweeping.costs"


#: Every cost function by name; ``--cost`` terms are looked up here.
COSTS: Registry[type[CostFunction]] = Registry(
    "cost function", ENTRY_POINT_GROUP, UnknownCostError, subclass_of(CostFunction),
    builtins={c.name: c for c in (Clearance, Frontier, Narrowing, PathLength)})


#: Names of every registered cost function (built-ins and entry points), sorted.
available_costs = COSTS.names
#: The class registered as a name, named by a ``module:Class`` path, or an entry point
#: (:class:`~planners.exceptions.UnknownCostError` lists what is available).
cost_class = COSTS.load


def make_cost(name: str) -> CostFunction:
    """A new instance (default arguments) of the cost function ``name``."""
    return COSTS.make(name)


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
