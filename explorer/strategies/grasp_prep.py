"""``grasp``: explore an object for a parallel-jaw (Panda hand) grasp from above.

A grasp planner (:mod:`explorer.grasping`) needs two things of a map: localized
contacts with normals on two opposite faces, and known-free space wherever the
hand's fingers, palm, approach and closing sweep will be. The scripted
protocol spends its time on the top face first; this strategy spends it on
what a top-down grasp across the object's narrow horizontal side needs:

0. **The top**: one probe down at the middle of the target volume's top (the
   target volume is all that is known: :mod:`explorer.runtime.prior`); where it
   touches is the top the grasp is laid out from (the target's top if it
   touches nothing).
1. **Probes** on the two faces of the target volume across its narrow side
   (the closing axis), at ``columns`` offsets along the face and ``depths``
   below the measured top, each run as the scripted strategy runs them
   (tilted finger, guarded approach, back-off and sweeps), with the first
   ``variants`` of its roll variants
   (:func:`explorer.strategies.layouts.probe_variants`). Where a face's probes
   touch is that face of the **measured box**.
2. **Clearing lines**, laid out from the measured box: the finger held straight
   down, its tip run (guarded) down the columns beside the two faces where the
   hand's fingers go, from above the target volume to below the lowest pad, and
   across a slab just above the top where the palm goes. They only sweep free
   space unless something unexpected is in the way, in which case the contact
   is recorded like any other and the line retreats.

Everything is laid out from the target volume, what the probes measured, the
hand's geometry (:func:`robots.hand.panda_hand_geometry`) and the finger's
section, so it applies to objects not seen before; an object whose narrow side
does not fit the hand opening still gets probes and clearing lines, and
:mod:`explorer.grasping` will say the pairs are too wide.

Safety is the probes' (:mod:`explorer.strategies.probes`): every line keeps the
rigid bodies outside the target volume or in its emptied voxels, and the distal
link above the table.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from explorer.runtime.strategy import DONE, Done, Strategy, StrategyContext, Tick
from explorer.strategies.layouts import ProbeSequence, finger_section, probe_variants, start_probes
from explorer.strategies.probe_options import ProbeOptions
from explorer.strategies.sites import Z_AXIS, Segment, Site
from explorer.sweeping.sweeper import Sweeper
from robots.hand import panda_hand_geometry
from sim.control import JointPath, JointSetpoint
from sim.observation import Observation


def cover(a: float, b: float, width: float) -> list[float]:
    """Centres of the fewest ``width``-wide strips [m] that cover ``[a, b]``, evenly spaced."""
    if b - a <= width:
        return [0.5 * (a + b)]
    n = int(np.ceil((b - a - width) / (0.9 * width))) + 1
    return [float(v) for v in np.linspace(a + width / 2, b - width / 2, n)]


@dataclass(frozen=True)
class GraspPrepOptions(ProbeOptions):
    """Options of ``grasp``: how probes move (:class:`ProbeOptions`), and where.

    Attributes:
        depths: heights [m] below the measured top of the contacts probed (the
            grasp centres' heights).
        columns: offsets [m] along each face, from its centre, of the probes.
        variants: how many of the probe variants to run per probe (1-5:
            straight, rolled both ways, shifted both ways).
        jaw_clearance: gap [m] between an open jaw and its contact the
            clearing lines leave room for (the grasp planner's default).
        gap: how far [m] outside the measured faces the clearing lines run.
        deepen: how many times a probe that touched nothing and was cut short is
            run again, deeper (:class:`~explorer.strategies.layouts.ProbeSequence`).
    """

    depths: tuple[float, ...] = (0.016, 0.028)
    columns: tuple[float, ...] = (-0.009, 0.0, 0.009)
    variants: int = 1
    jaw_clearance: float = 0.008
    gap: float = 0.001
    deepen: int = 3

    def validate(self) -> None:  # noqa: D102
        super().validate()
        if not self.depths or min(self.depths) <= 0 or not self.columns:
            raise self._fail("depths", "lengths > 0 [m], with at least one column")
        if not 1 <= self.variants <= 5:
            raise self._fail("variants", "in 1..5")
        self.require_at_least(0.0, "gap", "jaw_clearance", "deepen")
        self.require_finite("columns")


class GraspPrepStrategy(Strategy[GraspPrepOptions]):
    """Probe two opposite faces and sweep the space a top-down grasp needs.

    Options: :class:`GraspPrepOptions` (keywords or an instance).
    """

    name: ClassVar[str] = "grasp"
    options_class = GraspPrepOptions

    def reset(self, ctx: StrategyContext, obs: Observation) -> None:  # noqa: D102
        o = self.options
        self._ctx = ctx
        self.probes = start_probes(ctx, obs, o)
        self._target_lo, self._target_hi = self.probes.lo.copy(), self.probes.hi.copy()
        # the measured box: the target volume until the probes say where the object is
        self._lo, self._hi = self._target_lo.copy(), self._target_hi.copy()
        self._stage = 0
        self._finished: list[ProbeSequence] = []  # the sequences of the stages done
        self._face_of: dict[int, int] = {}  # face site -> -1 / +1 (which face)
        self._reached: dict[int, float] = {}  # -1 / +1 -> farthest touch along its d
        centre = 0.5 * (self._lo + self._hi)
        top = Site(np.array([centre[0], centre[1], self._hi[2]]), -Z_AXIS, True)
        self.sequence = ProbeSequence([top], probe_variants(o.roll, o.side)[:1], deepen=o.deepen)

    def closing_axis(self) -> int:
        """World axis (0: x, 1: y) across the target volume's narrow horizontal side."""
        size = self._target_hi - self._target_lo
        return 0 if size[0] < size[1] else 1

    def _record(self) -> None:
        """Keep where the running probe touched, for the stage it belongs to."""
        depth = self.probes.touch_depth
        if depth is None or not self.probes.touched:
            return
        if self._stage == 0:
            self._hi[2] = min(self._hi[2], -depth)  # a top probe's d is -z
            return
        face = self._face_of.get(self.sequence.site_now)
        if face is not None:
            self._reached[face] = max(self._reached.get(face, -np.inf), depth)

    def _next(self) -> list[Segment] | None:
        """The next probe of the stage running; the next stage when it is done."""
        while True:
            self._record()
            plan = self.sequence.next_probe(self.probes)
            if plan is not None or self._stage == 2:
                return plan
            self._stage += 1
            self._finished.append(self.sequence)
            o = self.options
            if self._stage == 1:
                sites = self._face_sites()
                self.sequence = ProbeSequence(sites, probe_variants(o.roll, o.side)[: o.variants],
                                              deepen=o.deepen)
            else:
                ax = self.closing_axis()
                if -1 in self._reached:  # the -face's probes approach along +ax
                    self._lo[ax] = max(self._lo[ax], self._reached[-1])
                if 1 in self._reached:
                    self._hi[ax] = min(self._hi[ax], -self._reached[1])
                self.sequence = ProbeSequence(self._clearing_lines(ax, *self._layout()), [])

    def _layout(self) -> tuple[list[float], list[float]]:
        """The columns and depths of the face probes on the measured box."""
        o = self.options
        lo, hi = self._lo, self._hi
        ox = 1 - self.closing_axis()
        half_face = 0.5 * float(hi[ox] - lo[ox])
        cols = [v for v in o.columns if abs(v) <= half_face] or [0.0]
        depths = [d for d in o.depths if d < hi[2] - lo[2]] or [0.5 * float(hi[2] - lo[2])]
        return cols, depths

    def sites(self) -> list[Site]:
        """The face probes' sites on the measured box, then its clearing lines."""
        ax = self.closing_axis()
        return self._face_sites() + self._clearing_lines(ax, *self._layout())

    def _face_sites(self) -> list[Site]:
        """The probes' sites on the target volume's two faces across the closing axis."""
        lo, hi = self._lo, self._hi
        c = 0.5 * (lo + hi)
        ax = self.closing_axis()
        ox = 1 - ax
        cols, depths = self._layout()
        sites: list[Site] = []
        for sign in (-1.0, 1.0):
            n = np.zeros(3)
            n[ax] = sign
            for depth in depths:
                for off in cols:
                    p = c.copy()
                    p[ax] = hi[ax] if sign > 0 else lo[ax]
                    p[ox] = c[ox] + off
                    p[2] = hi[2] - depth
                    self._face_of[len(sites)] = int(sign)
                    sites.append(Site(p, -n, False))
        return sites

    def _clearing_lines(self, ax: int, cols: list[float], depths: list[float]) -> list[Site]:
        """Vertical lines beside the two faces (fingers) and a horizontal slab (palm)."""
        ctx = self._ctx
        opt = self.options
        lo, hi = self._lo, self._hi
        c = 0.5 * (lo + hi)
        ox = 1 - ax
        res = 0.001
        section = finger_section(ctx.finger)
        width = section - 2 * res - 0.002  # what one pass empties, with room to spare
        hand = panda_hand_geometry()
        opening = float(hi[ax] - lo[ax]) + 2 * opt.jaw_clearance
        parts = hand.parts(min(opening, hand.max_opening))
        fingers = [(pc, ph) for box, pc, ph in parts if box.side]
        palm = [(pc, ph) for box, pc, ph in parts if not box.side]
        reach = max(abs(float(pc[1])) + float(ph[1]) for pc, ph in fingers) - 0.5 * opening
        finger_x = max(float(ph[0]) for _, ph in fingers) + res
        lowest = max(float(pc[2]) + float(ph[2]) for pc, ph in fingers) - hand.tcp
        z_top = float(ctx.target_hi[2]) + 0.005
        z_low = float(hi[2]) - max(depths) - lowest - 2 * res
        sites: list[Site] = []
        along = cover(c[ox] + min(cols) - finger_x, c[ox] + max(cols) + finger_x, width)
        across = cover(opt.gap + 0.5 * (section - width), opt.jaw_clearance + reach + res, width)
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
                    sites.append(Site(p, -Z_AXIS, False, end))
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
            sites.append(Site(p, d / np.linalg.norm(d), False, end))
        return sites

    def next_command(self, tick: Tick, sweeper: Sweeper
                     ) -> JointPath | JointSetpoint | Done | None:
        """The probes in order; :data:`DONE` once every probe and line has run."""
        cmd = self.probes.next_command(tick, self._next, sweeper)
        if cmd is None and self._stage == 2 and self.sequence.exhausted and self.probes.idle:
            return DONE
        return cmd

    def describe(self) -> dict[str, object]:
        """Options, and whether the budget let every probe and clearing line run.

        ``stage`` is the stage reached (0 top, 1 faces, 2 clearing lines); the probes
        counted are those of the stages laid out so far; ``measured_box`` is the
        box the clearing lines were laid out from; ``complies``, how often the
        finger caught during a back-off and the arm followed it; ``stalls``, how
        often a guarded move stopped on the arm's tracking error.
        """
        d = super().describe()
        if hasattr(self, "sequence"):
            done = self._stage == 2 and self.sequence.exhausted and self.probes.idle
            seqs = [*self._finished, self.sequence]
            d.update(stage=self._stage, probes_planned=sum(len(q.entries) for q in seqs),
                     probes_started=sum(q.started for q in seqs), complete=done,
                     measured_box=[self._lo.tolist(), self._hi.tolist()],
                     **self.probes.counts())
        return d
