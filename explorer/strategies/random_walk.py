"""``random``: random finger motions through the target volume (the baseline)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from explorer.runtime.options import Options
from explorer.runtime.strategy import Strategy, StrategyContext, Tick
from explorer.sweeping.sweeper import Sweeper
from robots.finger import FingerSpec
from robots.poses import make_pose, random_rotation
from sim.control import JointPath
from sim.observation import Observation


@dataclass(frozen=True)
class RandomOptions(Options):
    """Options of ``random``.

    Attributes:
        tilt: largest angle [rad] of the finger axis from straight down.
        max_velocity: joint speed limit [rad/s] (default: the context's).
    """

    tilt: float = 1.0
    max_velocity: float | None = None

    def validate(self) -> None:  # noqa: D102
        self.require_at_least(0.0, "tilt")
        self.require_positive("max_velocity", optional=True)


class RandomStrategy(Strategy[RandomOptions]):
    """Move the distal link to random poses in the target volume, one after another.

    Each goal is a uniformly random point of the target volume with a random
    orientation whose finger axis points downwards within ``tilt`` [rad] of
    vertical; it is reached by a straight joint-space path at the context's
    speed limit, unguarded. Goals the IK cannot reach are redrawn. Options:
    :class:`RandomOptions`.
    """

    name: ClassVar[str] = "random"
    options_class = RandomOptions
    _ctx: StrategyContext | None = None

    def reset(self, ctx: StrategyContext, obs: Observation) -> None:  # noqa: D102
        self._ctx = ctx
        self._q = np.asarray(obs.q_arm, dtype=np.float64).copy()
        self._pending = True

    def _goal(self) -> np.ndarray | None:
        ctx = self._ctx
        assert ctx is not None
        for _ in range(20):
            p = ctx.rng.uniform(ctx.target_lo, ctx.target_hi)
            while True:
                R = random_rotation(ctx.rng)
                if R[2, 2] <= -np.cos(self.options.tilt):  # link z axis (finger axis) points down
                    break
            ik = ctx.kinematics.ik(FingerSpec.DISTAL, make_pose(R, p), self._q)
            if ik.success:
                return ik.q
        return None

    def next_command(self, tick: Tick, sweeper: Sweeper) -> JointPath | None:  # noqa: D102
        if not (self._pending or tick.path_done):
            return None
        self._pending = False
        self._q = np.asarray(tick.obs.q_arm, dtype=np.float64).copy()
        q = self._goal()
        if q is None:
            self._pending = True
            return None
        ctx = self._ctx
        assert ctx is not None
        v = self.options.max_velocity or ctx.max_joint_velocity
        return JointPath(q[None, :], max_velocity=v)
