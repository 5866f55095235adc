"""The agent knows the target volume and nothing else of the object (issue: honest ground).

With one explicit target volume, two different objects inside it must give the
same commanded motions until the first contact: anything a strategy knew of the
object beyond the target volume would show as a difference before it touched.
"""

from __future__ import annotations

import multiprocessing as mp
from concurrent.futures import ProcessPoolExecutor
from typing import Any

import numpy as np
import pytest

from explorer.runtime.config import EpisodeConfig
from explorer.runtime.episode import EpisodeRuntime, drive
from explorer.runtime.strategy import DONE, Strategy, StrategyContext, Tick
from explorer.strategies import make_strategy
from explorer.sweeping.sweeper import Sweeper
from sim.observation import Observation

TARGET = ((0.45, -0.035, 0.0), (0.55, 0.055, 0.095))
BUDGET = 40.0
OBJECTS = (
    {"kind": "box", "size": [0.06, 0.04, 0.08], "position": [0.5, 0.0]},
    {"kind": "sphere", "radius": 0.03, "position": [0.49, 0.01]},
)


class UntilContact(Strategy):
    """Runs ``inner``, recording its commands, and ends at the first contact."""

    name = "until_contact"

    def __init__(self, inner: Strategy) -> None:
        super().__init__()
        self.inner = inner
        self.commands: list[tuple[float, Any]] = []
        self.contact_t: float | None = None

    def reset(self, ctx: StrategyContext, obs: Observation) -> None:
        self.inner.reset(ctx, obs)

    def next_command(self, tick: Tick, sweeper: Sweeper) -> Any:
        if tick.in_contact:
            self.contact_t = float(tick.obs.t)
            return DONE
        cmd = self.inner.next_command(tick, sweeper)
        if cmd is not None and cmd is not DONE:
            self.commands.append((float(tick.obs.t), np.asarray(cmd.waypoints).copy()))
        return cmd


def _record(strategy: str, obj: dict[str, Any]) -> tuple[float | None, list[tuple[float, Any]]]:
    cfg = EpisodeConfig(object=obj, strategy=strategy, target=TARGET, budget=BUDGET)
    rec = UntilContact(make_strategy(strategy))
    with EpisodeRuntime(cfg) as rt:
        drive(rt, rec, cfg.budget)
    return rec.contact_t, rec.commands


def _until_contact(strategy: str, obj: dict[str, Any]) -> UntilContact:
    """The episode in a fresh process (OMPL's generator is seeded once per process)."""
    with ProcessPoolExecutor(1, mp_context=mp.get_context("spawn")) as pool:
        contact_t, commands = pool.submit(_record, strategy, obj).result()
    rec = UntilContact(make_strategy(strategy))
    rec.contact_t, rec.commands = contact_t, commands
    return rec


@pytest.mark.slow
@pytest.mark.parametrize("strategy", ["scripted", "planned", "grasp", "random_probes"])
def test_two_objects_in_one_target_volume_give_one_motion_until_contact(strategy: str) -> None:
    a, b = (_until_contact(strategy, obj) for obj in OBJECTS)
    assert a.contact_t is not None or b.contact_t is not None, "an episode touches"
    t_first = min(BUDGET if r.contact_t is None else r.contact_t for r in (a, b))
    before_a = [(t, w) for t, w in a.commands if t < t_first]
    before_b = [(t, w) for t, w in b.commands if t < t_first]
    assert len(before_a) >= 2  # the strategy moved before it touched: there is something to compare
    assert len(before_a) == len(before_b)
    for (ta, wa), (tb, wb) in zip(before_a, before_b, strict=True):
        assert ta == tb
        assert np.array_equal(wa, wb)
