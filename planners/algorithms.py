"""OMPL planners by name (:data:`PLANNERS`). Plain RRT is refused: it ignores objectives.

A planner of your own is an :class:`Algorithm`, or any callable that builds an
``ompl.base.Planner`` from a ``SpaceInformation`` (an OMPL planner class is one),
given as ``module:attr`` or registered under the entry-point group
``space_sweeping.planners`` (see :mod:`planners.plugins`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from ompl import base as ob
from ompl import geometric as og

from planners.exceptions import UnknownPlannerError
from planners.plugins import Registry


@dataclass(frozen=True)
class Algorithm:
    """A registered OMPL planner.

    Attributes:
        name: canonical name.
        make: builds the planner for a space information.
        optimizing: whether it optimizes the objective (else: feasibility only).
    """

    name: str
    make: Callable[[ob.SpaceInformation], ob.Planner]
    optimizing: bool


def _rrtstar(si: ob.SpaceInformation) -> ob.Planner:
    # k-nearest rewiring: fewer (Python) motion costs per iteration than the r-disc default
    p = og.RRTstar(si)
    p.setKNearest(True)
    p.setGoalBias(0.1)
    return p


def _algorithm(name: str, obj: object) -> Algorithm:
    """A registered :class:`Algorithm`, or one made of a callable ``si -> ob.Planner``."""
    if isinstance(obj, Algorithm):
        return obj
    if callable(obj):  # an OMPL planner class or a factory of one
        return Algorithm(name, obj, optimizing=False)
    raise TypeError(f"{obj!r} is neither an Algorithm nor a callable returning an OMPL planner")


#: The default: asymptotically optimal, robust with any objective.
DEFAULT = "rrtstar"

#: Every planner by name; ``--planner`` and :class:`PlannerOptions` look names up here.
PLANNERS: Registry[Algorithm] = Registry(
    "planner",
    "space_sweeping.planners",
    UnknownPlannerError,
    _algorithm,
    builtins={a.name: a for a in (
        Algorithm("rrtstar", _rrtstar, True),
        Algorithm("informed_rrtstar", og.InformedRRTstar, True),
        Algorithm("bitstar", og.BITstar, True),
        Algorithm("aorrtc", og.AORRTC, True),
        Algorithm("rrtconnect", og.RRTConnect, False),
    )},
    aliases={"rrt_star": "rrtstar", "informedrrtstar": "informed_rrtstar",
             "informed_rrt_star": "informed_rrtstar", "bit_star": "bitstar",
             "rrt_connect": "rrtconnect"},
    refused={"rrt": "plain RRT ignores optimization objectives: use rrtstar for cost-driven "
                    "planning or rrtconnect for feasibility"},
)


#: The planner registered as a name, ``module:attr`` or entry point
#: (:class:`~planners.exceptions.UnknownPlannerError` lists what is available; ``rrt``
#: says why it is refused).
algorithm = PLANNERS.load
#: Names of the registered and installed planners, sorted.
available_planners = PLANNERS.names
