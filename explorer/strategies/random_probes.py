"""``random_probes``: the guarded probes of ``scripted`` at random places (a fair baseline).

The ``random`` baseline moves the arm anywhere at full speed and so crashes
through the object; its coverage says little about how well motions are
chosen. This one keeps every guard of :class:`ScriptedStrategy` (approach
slowly, stop on contact, back off, sweep the faces that met the surface, rigid
bodies clear of the object's box) and only chooses *where* at random: each probe
is aimed at a uniformly random point of a uniformly random face of the object's
box (top or one of the four sides), rolled and shifted by random amounts within
the scripted ranges. Comparing ``planned`` with it measures what planning adds
under the same safety.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from explorer.strategies.base import StrategyContext
from explorer.strategies.scripted import ScriptedStrategy, _Segment, _Site, _Variant
from sim.world import Observation

_Z = np.array([0.0, 0.0, 1.0])


class RandomProbesStrategy(ScriptedStrategy):
    """Guarded probes at random sites of the object's box (see the module doc).

    Args:
        attempts: random sites drawn per probe before giving up on this tick.
        **options: the guarded motions' options (see :class:`ScriptedStrategy`).
    """

    name: ClassVar[str] = "random_probes"

    def __init__(self, attempts: int = 20, **options: object) -> None:
        super().__init__(**options)  # type: ignore[arg-type]
        self.attempts = int(attempts)

    def reset(self, ctx: StrategyContext, obs: Observation) -> None:  # noqa: D102
        super().reset(ctx, obs)
        self._rng = ctx.rng

    def _random_site(self) -> _Site:
        lo, hi, rng = self._lo, self._hi, self._rng
        face = int(rng.integers(5))
        p = rng.uniform(lo, hi)
        if face == 4:
            p[2] = hi[2]
            return _Site(p, -_Z, True)
        axis, sign = divmod(face, 2)
        n = np.zeros(3)
        n[axis] = 1.0 if sign else -1.0
        p[axis] = hi[axis] if sign else lo[axis]
        p[2] = rng.uniform(lo[2] + 0.25 * (hi[2] - lo[2]), hi[2])
        return _Site(p, -n, False)

    def _next_probe(self) -> list[_Segment] | None:
        for _ in range(self.attempts):
            var = _Variant(float(self._rng.uniform(-self.roll, self.roll)),
                           float(self._rng.uniform(-self.side, self.side)))
            plan = self._plan_probe(self._random_site(), var)
            if plan is not None:
                self._probes_run += 1
                return plan
        return None

    def describe(self) -> dict[str, object]:  # noqa: D102
        d = super().describe()
        d.update({"name": self.name, "attempts": self.attempts})
        return d
