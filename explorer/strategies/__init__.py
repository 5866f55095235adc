"""Strategies: plug-ins that choose the arm's next motion, one per file, found by name.

A strategy composes the guarded-probe executor (:mod:`.probes`), site layouts
(:mod:`.layouts`) and motion helpers (:mod:`.motions`). May import
:mod:`explorer.runtime` and below; never the evaluation (ground truth) above it.
"""

from typing import TYPE_CHECKING

from planners.plugins import lazy_exports

if TYPE_CHECKING:
    from explorer.runtime.strategy import DONE, Done, Strategy, StrategyContext, Tick
    from explorer.strategies.check import check_strategy
    from explorer.strategies.registry import (
        ENTRY_POINT_GROUP,
        STRATEGIES,
        available_strategies,
        make_strategy,
        strategy_class,
    )

__all__ = [
    "DONE",
    "ENTRY_POINT_GROUP",
    "STRATEGIES",
    "Done",
    "Strategy",
    "StrategyContext",
    "Tick",
    "available_strategies",
    "check_strategy",
    "make_strategy",
    "strategy_class",
]

__getattr__, __dir__ = lazy_exports(__name__, {
    "DONE": "explorer.runtime.strategy:DONE",
    "ENTRY_POINT_GROUP": "explorer.strategies.registry:ENTRY_POINT_GROUP",
    "STRATEGIES": "explorer.strategies.registry:STRATEGIES",
    "Done": "explorer.runtime.strategy:Done",
    "Strategy": "explorer.runtime.strategy:Strategy",
    "StrategyContext": "explorer.runtime.strategy:StrategyContext",
    "Tick": "explorer.runtime.strategy:Tick",
    "available_strategies": "explorer.strategies.registry:available_strategies",
    "check_strategy": "explorer.strategies.check:check_strategy",
    "make_strategy": "explorer.strategies.registry:make_strategy",
    "strategy_class": "explorer.strategies.registry:strategy_class",
})
