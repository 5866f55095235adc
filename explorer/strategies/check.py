"""``check_strategy``: what every strategy must do, for plug-in authors to run on their own class.

Like Gymnasium's ``utils/env_checker.py: check_env``: it builds the strategy, runs
it in short closed-loop episodes on the default box and raises
:class:`~explorer.exceptions.StrategyCheckError` with every check that failed:

1. a :class:`~explorer.runtime.strategy.Strategy` subclass with a ``name``, whose
   ``options_class`` is a frozen :class:`~explorer.runtime.options.Options`
   dataclass that builds from its defaults and refuses an unknown option;
2. ``describe()`` is a JSON-ready dict that names the strategy, before and after
   an episode, and its options read back into an equal ``options_class``;
3. every command is ``None``, :data:`~explorer.runtime.strategy.DONE` or a
   :class:`~sim.control.JointPath` of waypoints within the arm's joint limits;
4. two episodes from one seed give the same commands (a run repeats from its seed).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from collections.abc import Mapping
from typing import Any, ClassVar

import numpy as np

from explorer.exceptions import ExplorerError, InvalidInputError, StrategyCheckError
from explorer.runtime.config import EpisodeConfig
from explorer.runtime.episode import EpisodeRuntime, drive
from explorer.runtime.options import Options
from explorer.runtime.strategy import DONE, Done, Strategy, StrategyContext, Tick
from explorer.strategies.registry import strategy_class
from explorer.sweeping.sweeper import Sweeper
from sim.control import JointPath, JointSetpoint
from sim.observation import Observation


class _Watch(Strategy):
    """Passes an inner strategy's commands through, checking and fingerprinting them."""

    name: ClassVar[str] = "watch"

    def __init__(self, inner: Strategy, problems: list[str]) -> None:
        super().__init__()
        self.inner = inner
        self.problems = problems
        self.digest = hashlib.sha256()
        self.commands = 0

    def reset(self, ctx: StrategyContext, obs: Observation) -> None:
        self._lo, self._hi = ctx.q_lower, ctx.q_upper
        self.inner.reset(ctx, obs)

    def next_command(self, tick: Tick, sweeper: Sweeper
                     ) -> JointPath | JointSetpoint | Done | None:
        out = self.inner.next_command(tick, sweeper)
        if out is None or out is DONE:
            self.digest.update(repr(out).encode())
            return out
        if isinstance(out, JointSetpoint):
            w, more = out.q, out.qd
        elif isinstance(out, JointPath):
            w, more = out.waypoints, np.array([out.max_velocity, out.max_acceleration])
        else:
            self.problems.append(f"next_command returned {type(out).__name__}, not a JointPath, "
                                 "a JointSetpoint, None or DONE")
            return None
        if np.any(w < self._lo - 1e-9) or np.any(w > self._hi + 1e-9):
            self.problems.append(f"a {type(out).__name__} leaves the arm's joint limits")
        self.commands += 1
        self.digest.update(w.tobytes())
        self.digest.update(more.tobytes())
        return out


def _describe(strategy: Strategy, cls: type[Strategy], problems: list[str]) -> None:
    try:
        d = strategy.describe()
        json.dumps(d)
    except (TypeError, ValueError) as exc:
        problems.append(f"describe() is not JSON-ready: {exc}")
        return
    if not isinstance(d, Mapping) or d.get("name") != cls.name:
        problems.append(f"describe() must be a dict with 'name' = {cls.name!r}, got {d!r}")
        return
    fields = {f.name for f in dataclasses.fields(cls.options_class)}
    try:
        again = cls.options_class(**{k: v for k, v in d.items() if k in fields})
    except (ExplorerError, TypeError) as exc:
        problems.append(f"the options in describe() do not build {cls.options_class.__name__}: "
                        f"{exc}")
        return
    if again != strategy.options:
        problems.append("the options in describe() differ from the strategy's options")


def _episode(cls: type[Strategy], options: Mapping[str, Any], budget: float, seed: int,
             problems: list[str]) -> _Watch:
    watch = _Watch(cls(**options), problems)
    with EpisodeRuntime(EpisodeConfig(budget=budget, seed=seed)) as rt:
        drive(rt, watch, budget)
    return watch


def check_strategy(strategy: str | type[Strategy], budget: float = 2.0, seed: int = 0,
                   **options: Any) -> dict[str, Any]:
    """Check a strategy class (or its name, ``module:Class``) as every strategy must pass.

    Args:
        strategy: the class, or a name the registry resolves.
        budget: simulated time [s] of each of the two short episodes.
        seed: the episodes' seed.
        **options: options to build it with (default: its defaults).

    Returns:
        ``{"strategy": name, "commands": paths commanded per episode}``.

    Raises:
        StrategyCheckError: every check that failed, one line each.
        UnknownStrategyError: ``strategy`` is a name nobody answers to.
    """
    cls = strategy_class(strategy) if isinstance(strategy, str) else strategy
    label = getattr(cls, "__qualname__", repr(cls))
    if not (isinstance(cls, type) and issubclass(cls, Strategy)):
        raise StrategyCheckError(label, [f"{cls!r} is not a Strategy subclass"])
    problems: list[str] = []
    if not isinstance(getattr(cls, "name", None), str) or not cls.name:
        problems.append("the class has no 'name' (a non-empty str class attribute)")
    oc = cls.options_class
    if not (dataclasses.is_dataclass(oc) and issubclass(oc, Options)
            and oc.__dataclass_params__.frozen):  # type: ignore[attr-defined]
        problems.append("options_class must be a frozen dataclass derived from Options")
    try:
        built = cls(**options)
    except ExplorerError as exc:
        raise StrategyCheckError(label, [*problems, f"it does not build: {exc}"]) from exc
    try:
        cls(**options, _no_such_option_=1)
        problems.append("an unknown option is accepted (it must raise InvalidInputError)")
    except InvalidInputError:
        pass
    _describe(built, cls, problems)
    if problems:
        raise StrategyCheckError(label, problems)
    first = _episode(cls, options, budget, seed, problems)
    _describe(first.inner, cls, problems)
    second = _episode(cls, options, budget, seed, problems)
    if first.digest.digest() != second.digest.digest():
        problems.append("two episodes from one seed gave different commands")
    if problems:
        raise StrategyCheckError(label, sorted(set(problems)))
    return {"strategy": cls.name, "commands": first.commands}
