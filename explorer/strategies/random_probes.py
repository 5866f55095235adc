"""``random_probes``: the baseline, held to the same rules as every strategy.

Guarded approaches from random points on the target volume's boundary (its top
and four sides; the bottom is the table), each in a random inward direction
(within ``spread`` of the face's inward normal) with a random finger tilt
(``tilt_spread`` about the executor's ``tilt`` or ``top_tilt``), backing off on
contact. It runs on the guarded-probe executor (:mod:`explorer.strategies.probes`),
so the rigid bodies keep outside the target volume or in voxels the map has
emptied and only the compliant distal link enters unexplored space: what it
emptied is sound if the sweeper and the detector are. By default it does none
of the executor's post-contact face sweeps (``sweep = 0``): a contact is backed
away from, as a plain guarded prober would. Nothing is laid out from the object:
only the target volume and the episode's seeded generator decide where it goes.

This is the denominator of ``explorer compare``'s ratios; ``random`` (unguarded
joint-space motions) stays as the crash reference.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from explorer.runtime.strategy import Strategy, StrategyContext, Tick
from explorer.strategies.layouts import FACES, start_probes
from explorer.strategies.probe_options import ProbeOptions
from explorer.strategies.sites import Z_AXIS, Segment, Site, Variant
from explorer.sweeping.sweeper import Sweeper
from sim.control import JointPath, JointSetpoint
from sim.observation import Observation


@dataclass(frozen=True)
class RandomProbesOptions(ProbeOptions):
    """Options of ``random_probes`` (and every :class:`ProbeOptions` field).

    Attributes:
        spread: largest angle [rad] between an approach and the face's inward normal.
        tilt_spread: the finger's tilt is the executor's ``tilt`` (``top_tilt`` on
            the top) plus a uniform draw in ``[-tilt_spread, tilt_spread]`` [rad].
        tries: random draws per probe before giving up for a while (a draw
            whose start or approach is out of reach is dropped).
        idle_ticks: control ticks to wait after ``tries`` draws all failed.
        sweep: see :class:`ProbeOptions` (0 here: back off, no face sweeps).
    """

    spread: float = 0.6
    tilt_spread: float = 0.3
    tries: int = 20
    idle_ticks: int = 24
    sweep: float = 0.0

    def validate(self) -> None:  # noqa: D102
        super().validate()
        self.require_at_least(0.0, "spread", "tilt_spread")
        self.require_positive("tries")
        self.require_at_least(0, "idle_ticks")


class RandomProbesStrategy(Strategy[RandomProbesOptions]):
    """Guarded approaches from random points of the target volume's boundary.

    Options: :class:`RandomProbesOptions` (keywords or an instance).
    """

    name: ClassVar[str] = "random_probes"
    options_class = RandomProbesOptions

    def reset(self, ctx: StrategyContext, obs: Observation) -> None:  # noqa: D102
        self._rng = ctx.rng
        self.probes = start_probes(ctx, obs, self.options)
        self.drawn = 0
        self.planned = 0
        self._idle = 0

    def draw(self) -> tuple[Site, Variant]:
        """A random site on the target volume's top or sides, and a random tilt."""
        o, rng = self.options, self._rng
        lo, hi = self.probes.lo, self.probes.hi
        size = hi - lo
        # a face with probability by its area, a point uniform on it
        areas = {"top": size[0] * size[1], "-x": size[1] * size[2], "+x": size[1] * size[2],
                 "-y": size[0] * size[2], "+y": size[0] * size[2]}  # fmt: skip
        names = list(areas)
        w = np.array([areas[n] for n in names])
        face = names[int(rng.choice(len(names), p=w / w.sum()))]
        axis, sign = FACES[face]
        p = lo + rng.uniform(0.0, 1.0, 3) * size
        p[axis] = hi[axis] if sign > 0 else lo[axis]
        inward = np.zeros(3)
        inward[axis] = -sign
        # a direction within `spread` of the inward normal, uniform in angle about it
        theta = rng.uniform(0.0, o.spread)
        phi = rng.uniform(0.0, 2.0 * np.pi)
        u = np.cross(inward, Z_AXIS if axis != 2 else np.array([1.0, 0.0, 0.0]))
        u /= np.linalg.norm(u)
        v = np.cross(inward, u)
        d = np.cos(theta) * inward + np.sin(theta) * (np.cos(phi) * u + np.sin(phi) * v)
        if face != "top":
            # the executor tilts a side approach's finger about the horizontal: keep d
            # well off vertical
            d[2] = float(np.clip(d[2], -0.5, 0.5))
        d /= np.linalg.norm(d)
        self.drawn += 1
        return Site(p, d, face == "top"), Variant(rng.uniform(-o.tilt_spread, o.tilt_spread), 0.0)

    def _next(self) -> list[Segment] | None:
        if self._idle > 0:
            self._idle -= 1
            return None
        for _ in range(self.options.tries):
            site, var = self.draw()
            plan = self.probes.plan_probe(site, var)
            if plan is not None:
                self.planned += 1
                return plan
        self._idle = self.options.idle_ticks
        return None

    def next_command(self, tick: Tick, sweeper: Sweeper) -> JointPath | JointSetpoint | None:  # noqa: D102
        return self.probes.next_command(tick, self._next, sweeper)

    def describe(self) -> dict[str, object]:
        """Options, how many random probes were drawn and planned, and ``complies``.

        ``complies``: how often the finger caught on the object during a back-off
        and the arm followed it (``ProbeOptions.strain``); ``stalls``, how often a
        guarded move stopped on the arm's tracking error (``EpisodeConfig.stall_lag``).
        """
        d = super().describe()
        if hasattr(self, "probes"):
            d.update(probes_drawn=self.drawn, probes_planned=self.planned,
                     **self.probes.counts())
        return d
