"""``RecordedStrategy``: a wrapper that samples the map's Contact voxels during an episode.

It drives the wrapped strategy unchanged (one method overridden in spirit: each
``next_command`` is passed through) and, every ``interval`` simulated seconds, keeps
the indices of the map's Contact voxels. :mod:`explorer.evaluation.compare` turns those samples
into coverage against simulated time afterwards, with the ground truth the agent
never sees. Samples are handed over through :func:`take_recording` by ``token``
(the wrapper is built inside :func:`explorer.runtime.episode.run_episode`).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from explorer.map.voxel_map import State
from explorer.strategies.base import DONE, Strategy, StrategyContext, Tick
from explorer.sweeping.sweeper import Sweeper
from sim.control import JointPath
from sim.world import Observation

_RECORDINGS: dict[str, list[tuple[float, NDArray[np.int64]]]] = {}


def take_recording(token: str) -> list[tuple[float, NDArray[np.int64]]]:
    """The samples ``(t [s], Contact voxel indices (n, 3))`` recorded under ``token``."""
    return _RECORDINGS.pop(token, [])


class RecordedStrategy(Strategy):
    """Run ``inner`` and sample the map's Contact voxels every ``interval`` [s] (simulated).

    Args:
        inner: the wrapped strategy's name (or ``module:Class``).
        token: key under which :func:`take_recording` returns the samples.
        interval: simulated time [s] between samples.
        inner_options: keyword options of the wrapped strategy.
    """

    name: ClassVar[str] = "recorded"

    def __init__(self, inner: str, token: str, interval: float = 1.0,
                 inner_options: Mapping[str, Any] | None = None) -> None:
        from explorer.strategies import make_strategy

        self.inner = make_strategy(inner, **dict(inner_options or {}))
        self.token = str(token)
        self.interval = float(interval)
        self._next = 0.0
        self._samples: list[tuple[float, NDArray[np.int64]]] = []
        _RECORDINGS[self.token] = self._samples

    @property
    def planning_times(self) -> list[float] | None:
        """The wrapped strategy's planning times [s], if it plans."""
        return getattr(self.inner, "planning_times", None)

    def reset(self, ctx: StrategyContext, obs: Observation) -> None:  # noqa: D102
        self._samples.clear()
        self._next = 0.0
        self.inner.reset(ctx, obs)

    def _sample(self, t: float, sweeper: Sweeper) -> None:
        ijk = np.argwhere(sweeper.map.dense() == State.CONTACT).astype(np.int64)
        self._samples.append((t, ijk))

    def next_command(self, tick: Tick, sweeper: Sweeper) -> Any:  # noqa: D102
        t = float(tick.obs.t)
        if t >= self._next:
            self._sample(t, sweeper)
            self._next = t + self.interval
        out: JointPath | object | None = self.inner.next_command(tick, sweeper)
        if out is DONE:
            self._sample(t, sweeper)
        return out

    def describe(self) -> dict[str, object]:  # noqa: D102
        return self.inner.describe()
