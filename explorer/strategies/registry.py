"""Strategies by name (:data:`STRATEGIES`), with the planners' and costs' registry mechanism.

Built-ins are registered as ``module:Class`` strings, imported on first use; a
class of your own is found as ``module:Class`` (from the current folder or
``sys.path``) or through the entry-point group :data:`ENTRY_POINT_GROUP` of an
installed package (see :mod:`planners.plugins`).
"""

from __future__ import annotations

from typing import Any

from explorer.exceptions import UnknownStrategyError
from explorer.runtime.strategy import Strategy
from planners.plugins import Registry, subclass_of

ENTRY_POINT_GROUP = "space_sweeping.strategies"


#: Every strategy by name; ``--strategy`` and ``EpisodeConfig.strategy`` look names up here.
STRATEGIES: Registry[type[Strategy]] = Registry(
    "strategy", ENTRY_POINT_GROUP, UnknownStrategyError, subclass_of(Strategy), builtins={
        "grasp": "explorer.strategies.grasp_prep:GraspPrepStrategy",
        "planned": "explorer.strategies.planned:PlannedStrategy",
        "random": "explorer.strategies.random_walk:RandomStrategy",
        "random_probes": "explorer.strategies.random_probes:RandomProbesStrategy",
        "scripted": "explorer.strategies.scripted:ScriptedStrategy",
    })


#: Names of the built-in and installed strategies, sorted.
available_strategies = STRATEGIES.names
#: The strategy class registered as a name, named ``module:Class``, or an entry point
#: (:class:`~explorer.exceptions.UnknownStrategyError` lists what is available).
strategy_class = STRATEGIES.load


def make_strategy(name: str, **options: Any) -> Strategy:
    """A new strategy by name, ``module:Class`` or entry point, with ``options``.

    Raises:
        UnknownStrategyError: unknown name (the message lists what is available).
        InvalidInputError: bad options (the message says which and what is allowed).
    """
    return STRATEGIES.make(name, **options)
