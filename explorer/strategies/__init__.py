"""Strategies: plug-ins that choose the arm's next motion.

Built-ins are registered by name; a user's class is found as ``module:Class``
(importable from the current directory or ``sys.path``) or through the entry
point group ``space_sweeping.strategies`` of an installed package.
"""

from __future__ import annotations

import importlib
import importlib.metadata
import sys
from pathlib import Path
from typing import Any

from explorer.exceptions import InvalidInputError
from explorer.runtime.strategy import DONE, Strategy, StrategyContext, Tick

ENTRY_POINT_GROUP = "space_sweeping.strategies"

_BUILTIN = {
    "grasp": "explorer.strategies.grasp_prep:GraspPrepStrategy",
    "planned": "explorer.strategies.planned:PlannedStrategy",
    "random": "explorer.strategies.random_walk:RandomStrategy",
    "scripted": "explorer.strategies.scripted:ScriptedStrategy",
}


def _load(ref: str) -> Any:
    module, _, name = ref.partition(":")
    if str(Path.cwd()) not in sys.path:
        sys.path.append(str(Path.cwd()))
    try:
        return getattr(importlib.import_module(module), name)
    except (ImportError, AttributeError) as exc:
        raise InvalidInputError(f"cannot load strategy {ref!r}: {exc}") from exc


def available() -> list[str]:
    """Names of the built-in and installed strategies."""
    eps = importlib.metadata.entry_points(group=ENTRY_POINT_GROUP)
    return sorted({*_BUILTIN, *(e.name for e in eps)})


def make_strategy(name: str, **options: Any) -> Strategy:
    """Instantiate a strategy by name, ``module:Class`` or entry point.

    Raises:
        InvalidInputError: unknown name (the message lists what is available),
            a class that is not a :class:`Strategy`, or bad options.
    """
    if name in _BUILTIN:
        cls = _load(_BUILTIN[name])
    elif ":" in name:
        cls = _load(name)
    else:
        eps = {e.name: e for e in importlib.metadata.entry_points(group=ENTRY_POINT_GROUP)}
        if name not in eps:
            raise InvalidInputError(
                f"unknown strategy {name!r}; available: {', '.join(available())} (or module:Class)"
            )
        cls = eps[name].load()
    if not (isinstance(cls, type) and issubclass(cls, Strategy)):
        raise InvalidInputError(f"{name!r} is not a Strategy subclass")
    try:
        return cls(**options)
    except TypeError as exc:
        raise InvalidInputError(f"bad options for strategy {name!r}: {exc}") from exc


__all__ = [
    "DONE",
    "ENTRY_POINT_GROUP",
    "Strategy",
    "StrategyContext",
    "Tick",
    "available",
    "make_strategy",
]
