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
from planners.plugins import Registry

ENTRY_POINT_GROUP = "space_sweeping.strategies"


def _strategy_class(name: str, obj: object) -> type[Strategy]:
    if not (isinstance(obj, type) and issubclass(obj, Strategy)):
        raise TypeError(f"{obj!r} is not a Strategy subclass")
    return obj


#: Every strategy by name; ``--strategy`` and ``EpisodeConfig.strategy`` look names up here.
STRATEGIES: Registry[type[Strategy]] = Registry(
    "strategy",
    ENTRY_POINT_GROUP,
    UnknownStrategyError,
    _strategy_class,
    builtins={
        "grasp": "explorer.strategies.grasp_prep:GraspPrepStrategy",
        "planned": "explorer.strategies.planned:PlannedStrategy",
        "random": "explorer.strategies.random_walk:RandomStrategy",
        "scripted": "explorer.strategies.scripted:ScriptedStrategy",
    },
)


def available_strategies() -> list[str]:
    """Names of the built-in and installed strategies, sorted."""
    return STRATEGIES.names()


def strategy_class(name: str) -> type[Strategy]:
    """The strategy class registered as ``name``, named ``module:Class``, or an entry point.

    Raises:
        UnknownStrategyError: nothing of that name (the message lists what is available).
    """
    return STRATEGIES.load(name)


def make_strategy(name: str, **options: Any) -> Strategy:
    """A new strategy by name, ``module:Class`` or entry point, with ``options``.

    Raises:
        UnknownStrategyError: unknown name (the message lists what is available).
        InvalidInputError: bad options (the message says which and what is allowed).
    """
    return strategy_class(name)(**options)
