"""Cost functions: a batched-density base class, one class per file, a registry by name."""

from planners.costs.base import CostContext, CostFunction, StateBatch
from planners.costs.check import check_cost
from planners.costs.clearance import Clearance
from planners.costs.frontier import Frontier
from planners.costs.narrowing import Narrowing
from planners.costs.path_length import PathLength
from planners.costs.registry import (
    ENTRY_POINT_GROUP,
    available_costs,
    cost_class,
    make_cost,
    parse_cost,
)
from planners.costs.samples_in_mask import SamplesInMask
from planners.costs.weighted import WeightedSum

__all__ = [
    "ENTRY_POINT_GROUP",
    "Clearance",
    "CostContext",
    "CostFunction",
    "Frontier",
    "Narrowing",
    "PathLength",
    "SamplesInMask",
    "StateBatch",
    "WeightedSum",
    "available_costs",
    "check_cost",
    "cost_class",
    "make_cost",
    "parse_cost",
]
