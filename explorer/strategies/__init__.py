"""Strategies: plug-ins that choose the arm's next motion, one per file.

A strategy composes the guarded-probe executor (:mod:`.probes`), site layouts
(:mod:`.layouts`) and motion helpers (:mod:`.motions`); it may import
:mod:`explorer.runtime` and below, never the evaluation (ground truth) above it.
"""

from explorer.runtime.strategy import DONE, Done, Strategy, StrategyContext, Tick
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
    "make_strategy",
    "strategy_class",
]
