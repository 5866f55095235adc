"""``grasp``: explore an object for a parallel-jaw (Panda hand) grasp from above.

A grasp planner (:mod:`explorer.grasping.grasps`) needs two things of a map: localized
contacts with normals on two opposite faces, and known-free space wherever the
hand's fingers, palm, approach and closing sweep will be. The scripted
protocol spends its time on the top face first; this strategy spends it on
what a top-down grasp across the object's narrow horizontal side needs:

1. **Probes** on the two faces of the object's box across its narrow side
   (the closing axis), at ``columns`` offsets along the face and ``depths``
   below the top, each run as the scripted strategy runs them (tilted finger,
   guarded approach, back-off and sweeps), with the first ``variants`` of its
   roll variants.
2. **Clearing lines**: the finger held straight down, its tip run (guarded)
   down the columns beside those two faces where the hand's fingers go, from
   above the target volume to below the lowest pad, and across a slab just
   above the top where the palm goes. They only sweep free space unless
   something unexpected is in the way, in which case the contact is recorded
   like any other and the line retreats.

Everything is laid out from the object's box (the target volume shrunk by the
margin, the stand-in for the vision system), the hand's geometry
(:func:`sim.hand.panda_hand_geometry`) and the finger's section, so it applies
to objects not seen before; an object whose narrow side does not fit the hand
opening still gets probes and clearing lines, and :mod:`explorer.grasping.grasps` will
say the pairs are too wide.

Safety is the scripted strategy's: every line keeps the rigid bodies
``clearance`` outside the object's box and the distal link above the table.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from explorer.exceptions import InvalidInputError
from explorer.runtime.strategy import DONE, Done, Tick
from explorer.strategies.scripted import _Z, ScriptedStrategy, _Site, _Variant
from explorer.sweeping.sweeper import Sweeper
from robots.hand import panda_hand_geometry
from sim.control import JointPath


def cover(a: float, b: float, width: float) -> list[float]:
    """Centres of the fewest ``width``-wide strips [m] that cover ``[a, b]``, evenly spaced."""
    if b - a <= width:
        return [0.5 * (a + b)]
    n = int(np.ceil((b - a - width) / (0.9 * width))) + 1
    return [float(v) for v in np.linspace(a + width / 2, b - width / 2, n)]


class GraspPrepStrategy(ScriptedStrategy):
    """Probe two opposite faces and sweep the space a top-down grasp needs.

    Args:
        depths: heights [m] below the top of the object's box of the contacts
            probed (the grasp centres' heights).
        columns: offsets [m] along each face, from its centre, of the probes.
        variants: how many of the scripted roll variants to run per probe (1-5:
            straight, rolled both ways, shifted both ways).
        jaw_clearance: gap [m] between an open jaw and its contact the
            clearing lines leave room for (the grasp planner's default).
        gap: how far [m] outside the object's box the clearing lines run.
        **options: the scripted strategy's options (tilt, roll, clearance, ...).
    """

    name: ClassVar[str] = "grasp"

    def __init__(
        self,
        depths: tuple[float, ...] = (0.016, 0.028),
        columns: tuple[float, ...] = (-0.009, 0.0, 0.009),
        variants: int = 1,
        jaw_clearance: float = 0.008,
        gap: float = 0.001,
        **options: Any,
    ) -> None:
        options.setdefault("face_lines", ())  # its own clearing lines cover those columns
        super().__init__(**options)
        self.depths = tuple(float(v) for v in depths)
        self.columns = tuple(float(v) for v in columns)
        self.n_variants = int(variants)
        self.jaw_clearance = float(jaw_clearance)
        self.gap = float(gap)
        if not self.depths or min(self.depths) <= 0 or not self.columns:
            raise InvalidInputError("grasp strategy needs depths > 0 [m] and at least one column")
        if not 1 <= self.n_variants <= 5:
            raise InvalidInputError(f"variants must lie in 1..5, got {variants!r}")
        if not (np.isfinite(self.gap) and self.gap >= 0 and self.jaw_clearance >= 0):
            raise InvalidInputError("gap and jaw_clearance must be lengths >= 0 [m]")

    def _variants(self) -> list[_Variant]:
        return super()._variants()[: self.n_variants]

    def closing_axis(self) -> int:
        """World axis (0: x, 1: y) across the object's narrow horizontal side."""
        size = self._hi - self._lo
        return 0 if size[0] < size[1] else 1

    def _sites(self) -> list[_Site]:
        ctx = self._ctx
        assert ctx is not None
        lo, hi = self._lo, self._hi
        c = 0.5 * (lo + hi)
        ax = self.closing_axis()
        ox = 1 - ax
        half_face = 0.5 * float(hi[ox] - lo[ox])
        cols = [v for v in self.columns if abs(v) <= half_face] or [0.0]
        depths = [d for d in self.depths if d < hi[2] - lo[2]] or [0.5 * float(hi[2] - lo[2])]
        sites: list[_Site] = []
        for sign in (-1.0, 1.0):
            n = np.zeros(3)
            n[ax] = sign
            for depth in depths:
                for off in cols:
                    p = c.copy()
                    p[ax] = hi[ax] if sign > 0 else lo[ax]
                    p[ox] = c[ox] + off
                    p[2] = hi[2] - depth
                    sites.append(_Site(p, -n, False))
        sites += self._clearing_lines(ax, cols, depths)
        return sites

    def _clearing_lines(self, ax: int, cols: list[float], depths: list[float]) -> list[_Site]:
        """Vertical lines beside the two faces (fingers) and a horizontal slab (palm)."""
        ctx = self._ctx
        assert ctx is not None
        lo, hi = self._lo, self._hi
        c = 0.5 * (lo + hi)
        ox = 1 - ax
        res = 0.001
        section = self._finger_section()
        width = section - 2 * res - 0.002  # what one pass empties, with room to spare
        hand = panda_hand_geometry()
        opening = float(hi[ax] - lo[ax]) + 2 * self.jaw_clearance
        parts = hand.parts(min(opening, hand.max_opening))
        fingers = [(pc, ph) for box, pc, ph in parts if box.side]
        palm = [(pc, ph) for box, pc, ph in parts if not box.side]
        reach = max(abs(float(pc[1])) + float(ph[1]) for pc, ph in fingers) - 0.5 * opening
        finger_x = max(float(ph[0]) for _, ph in fingers) + res
        lowest = max(float(pc[2]) + float(ph[2]) for pc, ph in fingers) - hand.tcp
        z_top = float(ctx.target_hi[2]) + 0.005
        z_low = float(hi[2]) - max(depths) - lowest - 2 * res
        sites: list[_Site] = []
        along = cover(c[ox] + min(cols) - finger_x, c[ox] + max(cols) + finger_x, width)
        across = cover(self.gap + 0.5 * (section - width), self.jaw_clearance + reach + res, width)
        for sign in (-1.0, 1.0):
            face = hi[ax] if sign > 0 else lo[ax]
            for a in across:
                for o in along:
                    p = np.zeros(3)
                    p[ax] = face + sign * a
                    p[ox] = o
                    p[2] = z_top
                    end = p.copy()
                    end[2] = z_low
                    sites.append(_Site(p, -_Z, False, end))
        # the palm: a slab just above the top, across the whole target volume
        palm_x = max(float(ph[0]) for _, ph in palm) + res
        z_slab = float(hi[2]) + 0.006
        # ends far enough out that the finger empties the target volume's boundary voxels
        t_lo = float(ctx.target_lo[ax]) + 0.5 * width - 2 * res
        t_hi = float(ctx.target_hi[ax]) - 0.5 * width + 2 * res
        for k, o in enumerate(cover(c[ox] + min(cols) - palm_x, c[ox] + max(cols) + palm_x, width)):
            p = np.zeros(3)
            p[ox] = o
            p[2] = z_slab
            end = p.copy()
            p[ax], end[ax] = (t_lo, t_hi) if k % 2 == 0 else (t_hi, t_lo)
            d = end - p
            sites.append(_Site(p, d / np.linalg.norm(d), False, end))
        return sites

    def next_command(self, tick: Tick, sweeper: Sweeper) -> JointPath | Done | None:
        """The scripted loop; :data:`DONE` once every probe and line has run."""
        cmd = super().next_command(tick, sweeper)
        if cmd is None and self._plan_done():
            return DONE
        return cmd

    def describe(self) -> dict[str, object]:
        """Options, and whether the budget let every probe and clearing line run."""
        d = super().describe()
        for unused in ("top_grid", "side_columns", "side_levels", "faces", "top_tilt"):
            d.pop(unused, None)
        d.update(name=self.name, depths=list(self.depths), columns=list(self.columns),
                 variants=self.n_variants, jaw_clearance=self.jaw_clearance, gap=self.gap)
        if self._ctx is not None:
            d.update(probes_planned=len(self._probes), probes_started=self._next,
                     complete=self._plan_done())
        return d
