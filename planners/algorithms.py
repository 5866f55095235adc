"""OMPL planners by name. Plain RRT is not offered: it ignores optimization objectives."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from ompl import base as ob
from ompl import geometric as og

from planners.exceptions import UnknownPlannerError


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


ALGORITHMS: dict[str, Algorithm] = {
    a.name: a for a in (
        Algorithm("rrtstar", _rrtstar, True),
        Algorithm("informed_rrtstar", og.InformedRRTstar, True),
        Algorithm("bitstar", og.BITstar, True),
        Algorithm("aorrtc", og.AORRTC, True),
        Algorithm("rrtconnect", og.RRTConnect, False),
    )
}
#: The default: asymptotically optimal, robust with any objective.
DEFAULT = "rrtstar"


def _key(name: str) -> str:
    return name.strip().lower().replace("*", "star").replace("-", "_").replace(" ", "_")


_ALIASES = {"rrt_star": "rrtstar", "informedrrtstar": "informed_rrtstar",
            "informed_rrt_star": "informed_rrtstar", "bit_star": "bitstar",
            "rrt_connect": "rrtconnect"}


def algorithm(name: str) -> Algorithm:
    """The planner registered as ``name`` (case, ``*``/``star`` and ``-``/``_`` are free).

    Raises:
        UnknownPlannerError: unknown name (lists the available ones); ``rrt`` says why not.
    """
    key = _ALIASES.get(_key(name), _key(name))
    if key in ALGORITHMS:
        return ALGORITHMS[key]
    hint = ("plain RRT ignores optimization objectives: use rrtstar for cost-driven "
            "planning or rrtconnect for feasibility") if key == "rrt" else ""
    raise UnknownPlannerError(name, list(ALGORITHMS), hint)


def available_planners() -> list[str]:
    """Names of the registered planners, sorted."""
    return sorted(ALGORITHMS)
