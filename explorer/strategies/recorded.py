"""``RecordedStrategy``: a wrapper that samples the map's Contact voxels during an episode.

It drives the wrapped strategy unchanged (each ``next_command`` is passed through)
and, every ``interval`` simulated seconds, keeps the indices of the map's Contact
voxels in :attr:`RecordedStrategy.samples`. The caller keeps the wrapper and reads
the samples after the episode (``run_episode(cfg, strategy=wrapper)``);
:mod:`explorer.evaluation.compare` turns them into coverage against simulated
time, with the ground truth the agent never sees.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import ClassVar

import numpy as np
from numpy.typing import NDArray

from explorer.map.voxel_map import State
from explorer.runtime.strategy import DONE, Done, Strategy, StrategyContext, Tick
from explorer.sweeping.sweeper import Sweeper
from sim.control import JointPath, JointSetpoint
from sim.observation import Observation


class RecordedStrategy(Strategy):
    """Run ``inner`` and sample the map's Contact voxels every ``interval`` [s] (simulated).

    Args:
        inner: the wrapped strategy.
        interval: simulated time [s] between samples.

    Attributes:
        samples: ``(t [s], Contact voxel indices (n, 3))``, oldest first; a sample
            is also taken when the wrapped strategy ends the episode.
    """

    name: ClassVar[str] = "recorded"

    def __init__(self, inner: Strategy, interval: float = 1.0) -> None:
        self.inner = inner
        self.interval = float(interval)
        self._next = 0.0
        self.samples: list[tuple[float, NDArray[np.int64]]] = []

    @property
    def planning_times(self) -> Sequence[float]:  # type: ignore[override]
        """The wrapped strategy's planning times [s]."""
        return self.inner.planning_times

    def reset(self, ctx: StrategyContext, obs: Observation) -> None:  # noqa: D102
        self.samples = []
        self._next = 0.0
        self.inner.reset(ctx, obs)

    def _sample(self, t: float, sweeper: Sweeper) -> None:
        ijk = np.argwhere(sweeper.map.dense() == State.CONTACT).astype(np.int64)
        self.samples.append((t, ijk))

    def next_command(self, tick: Tick, sweeper: Sweeper  # noqa: D102
                     ) -> JointPath | JointSetpoint | Done | None:
        t = float(tick.obs.t)
        if t >= self._next:
            self._sample(t, sweeper)
            self._next = t + self.interval
        out = self.inner.next_command(tick, sweeper)
        if out is DONE:
            self._sample(t, sweeper)
        return out

    def describe(self) -> dict[str, object]:  # noqa: D102
        return self.inner.describe()
