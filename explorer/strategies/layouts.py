"""Site layouts on the target volume, and the fixed order in which a script probes them.

The object is known only through the target volume (a box that holds it, as a
camera gives it: :mod:`explorer.runtime.prior`). :func:`face_sites` lays
**sites** out on that box's top and sides, each approached along the face's
inward normal;
:func:`probe_variants` are the finger poses a site is probed in (straight, rolled
both ways, shifted both ways: the paper's rolling and side-to-side sweep);
:func:`face_line` is a **clearing line** beside a side site. :class:`ProbeSequence`
runs (site, variant) pairs in order, leaving a site whose first probe touched
nothing. The grasp strategy lays out its own sites (:mod:`explorer.strategies.grasp_prep`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from explorer.runtime.options import Options
from explorer.runtime.strategy import StrategyContext
from explorer.strategies.probe_options import ProbeOptions
from explorer.strategies.probes import ProbeExecutor
from explorer.strategies.sites import Z_AXIS, Segment, Site, Variant
from robots.finger import FingerSpec
from sim.observation import Observation

#: Faces of the object's box: name -> (world axis, sign of the outward normal).
FACES: dict[str, tuple[int, float]] = {
    "top": (2, 1.0), "-x": (0, -1.0), "+x": (0, 1.0), "-y": (1, -1.0), "+y": (1, 1.0),
}


@dataclass(frozen=True)
class FaceLayoutOptions(Options):
    """Where on the target volume the sites go.

    Attributes:
        top_grid: number of top sites along x and y.
        side_columns: number of side sites across each side face.
        side_levels: heights of side sites, as fractions [-] of the box height
            from the top (clipped to what the clearance allows).
        faces: the box's faces to visit, in order: ``top``, ``-x``, ``+x``,
            ``-y``, ``+y`` (world axes). For a map meant for a parallel-jaw
            grasp, opposite sides first (``("-y", "+y", "top")``).
        face_lines: after a side site's probes (if its first touched), clearing
            lines with the finger straight down, ``face_gap`` [m] outside the
            contact the site's probes met, from above the target volume to
            ``face_below`` [m] under the site's height (as the table and the
            rigid bodies allow), at these offsets [m] along the face: they sweep
            the wedge between the surface and the tilted finger's leading face,
            where a side contact's far candidates lie. Guarded like every
            approach. ``()`` disables them.
        face_gap, face_below: see ``face_lines`` [m].
        deepen: how many times a site's first probe is run again, deeper, when it
            touched nothing and was cut short (see :class:`ProbeSequence`).
    """

    top_grid: tuple[int, int] = (3, 3)
    side_columns: int = 3
    side_levels: tuple[float, ...] = (0.25, 0.6)
    faces: tuple[str, ...] = ("top", "-x", "+y", "+x", "-y")
    face_lines: tuple[float, ...] = (-0.005, 0.005)
    face_gap: float = 0.001
    face_below: float = 0.02
    deepen: int = 3

    def validate(self) -> None:  # noqa: D102
        unknown = sorted(set(self.faces) - set(FACES))
        if unknown or not self.faces or len(set(self.faces)) != len(self.faces):
            raise self._fail("faces", f"distinct names among {', '.join(FACES)}")
        self.require_at_least(0.0, "face_gap", "face_below")
        self.require_at_least(1, "top_grid", "side_columns")
        self.require_at_least(0, "deepen")
        self.require_finite("side_levels", "face_lines")


def start_probes(ctx: StrategyContext, obs: Observation, options: ProbeOptions
                 ) -> ProbeExecutor:
    """A probe executor started for an episode, on the target volume."""
    probes = ProbeExecutor(options)
    lo = np.asarray(ctx.target_lo, dtype=np.float64).copy()
    lo[2] = max(float(lo[2]), ctx.table_z)
    probes.reset(ctx, obs, lo, np.asarray(ctx.target_hi, dtype=np.float64).copy())
    return probes


def fractions(n: int) -> list[float]:
    """``n`` evenly spread fractions of a face, inset from its edges."""
    if n <= 1:
        return [0.5]
    return list(np.linspace(0.15, 0.85, n))


def face_sites(lo: NDArray[np.float64], hi: NDArray[np.float64],
               options: FaceLayoutOptions) -> list[Site]:
    """Sites on the faces of the box ``lo``..``hi`` [m], face by face in ``options.faces``."""
    c = 0.5 * (lo + hi)
    sites: list[Site] = []
    nx, ny = options.top_grid
    height = hi[2] - lo[2]
    for face in options.faces:
        if face == "top":
            for fx in fractions(nx):
                for fy in fractions(ny):
                    p = np.array(
                        [lo[0] + fx * (hi[0] - lo[0]), lo[1] + fy * (hi[1] - lo[1]), hi[2]]
                    )
                    sites.append(Site(p, -Z_AXIS, True))
            continue
        axis, sign = FACES[face]
        n = np.zeros(3)
        n[axis] = sign
        other = 1 - axis
        for level in options.side_levels:
            for f in fractions(options.side_columns):
                p = c.copy()
                p[axis] = hi[axis] if sign > 0 else lo[axis]
                p[other] = lo[other] + f * (hi[other] - lo[other])
                p[2] = hi[2] - level * height
                sites.append(Site(p, -n, False))
    return sites


def refined_layout(options: FaceLayoutOptions, level: int) -> FaceLayoutOptions:
    """The layout ``level`` times denser than ``options``' (``level`` 0: it).

    Each level adds two sites across every face's grid and two side levels, spread
    from 0.1 to 0.9 of the height (the lower ones are reached once the space above
    them has been emptied).
    """
    if level <= 0:
        return options
    nx, ny = options.top_grid
    k = 2 * level
    levels = tuple(float(f) for f in np.linspace(0.1, 0.9, len(options.side_levels) + k))
    return replace(options, top_grid=(nx + k, ny + k),
                   side_columns=options.side_columns + k, side_levels=levels)


def probe_variants(roll: float, side: float) -> list[Variant]:
    """Straight, rolled by ``+-roll`` [rad], shifted by ``+-side`` [m], in that order."""
    return [Variant(0.0, 0.0), Variant(roll, 0.0), Variant(-roll, 0.0),
            Variant(0.0, side), Variant(0.0, -side)]  # fmt: skip


def finger_section(spec: FingerSpec) -> float:
    """Width [m] of the distal link's (square) section, the width a clearing line sweeps."""
    lo, hi = spec.distal.local_bounds()
    return float(min(hi[0] - lo[0], hi[1] - lo[1]))


def face_line(site: Site, offset: float, ctx: StrategyContext,
              options: FaceLayoutOptions, surface: float) -> Site:
    """The clearing line ``offset`` [m] along a side site's face, just off the surface met.

    ``surface`` [m]: how far along the site's direction ``d`` the finger's leading
    face reached at the site's contacts (:attr:`ProbeExecutor.touch_depth`); the line
    runs ``face_gap`` short of it.
    """
    half = 0.5 * finger_section(ctx.finger)
    e = np.cross(site.d, Z_AXIS)
    e /= np.linalg.norm(e)
    p = site.p + (surface - float(site.p @ site.d)) * site.d
    base = p - (options.face_gap + half) * site.d + offset * e
    p0, p1 = base.copy(), base.copy()
    p0[2] = float(ctx.target_hi[2]) + 0.005
    # down past the site: a tilted tip face reaches ~15 mm below its leading edge
    p1[2] = float(site.p[2]) - options.face_below
    return Site(p0, -Z_AXIS, False, p1)


class ProbeSequence:
    """(site, variant) pairs run in a fixed order, skipping a site that touched nothing.

    A site whose first probe touched nothing is left at once (there is nothing to
    roll on). A side site's clearing lines are laid out when its probes are done,
    beside the surface they met (``lines(site, surface)``, ``surface`` the
    executor's :attr:`~ProbeExecutor.touch_depth`), and only if they met one.

    Args:
        sites: the sites, in order.
        variants: the finger poses every site (not a clearing line) is probed in.
        lines: clearing lines run after a side site's variants (default: none).
        deepen: how many times a site's first probe is run again when it touched
            nothing and was cut short where the rigid bodies would have left the
            space they may use: the voxels it emptied may let the next one reach
            farther. A rerun that would not reach ``deepen_step`` [m] farther is
            not run.
    """

    def __init__(self, sites: Sequence[Site], variants: Sequence[Variant],
                 lines: Callable[[Site, float], list[Site]] | None = None,
                 deepen: int = 0, deepen_step: float = 0.002) -> None:
        # a None variant stands for the site's clearing lines, laid out when reached
        self.entries: list[tuple[int, Site, Variant | None]] = []
        self._lines = lines
        for i, site in enumerate(sites):
            if site.end is not None:
                self.entries.append((i, site, Variant(0.0, 0.0)))
                continue
            self.entries += [(i, site, v) for v in variants]
            if not site.top and lines is not None:
                self.entries.append((i, site, None))
        self.started = 0
        self._site_now = -1
        self._site_ran = False
        self.deepen, self.deepen_step = int(deepen), float(deepen_step)
        self._first = self._deepened = 0
        self._reach = -np.inf

    @property
    def site_now(self) -> int:
        """Index (in ``sites``) of the site whose probe was planned last (-1: none yet)."""
        return self._site_now

    @property
    def exhausted(self) -> bool:
        """Every pair has been started or skipped."""
        return self.started >= len(self.entries)

    def next_probe(self, probes: ProbeExecutor) -> list[Segment] | None:
        """The next pair's probe planned by ``probes``, or None when none is left."""
        while True:
            if (self._site_ran and not probes.touched and probes.last_truncated
                    and self._deepened < self.deepen):
                # the site's first probe touched nothing and was cut short: deeper?
                self._deepened += 1
                _, first, v0 = self.entries[self._first]
                plan = probes.plan_probe(first, v0 if v0 is not None else Variant(0.0, 0.0))
                if plan is not None and probes.last_reach >= self._reach + self.deepen_step:
                    self._reach = probes.last_reach
                    return plan
                probes.last_truncated = False
            if self.started >= len(self.entries):
                return None
            i, site, var = self.entries[self.started]
            self.started += 1
            if i != self._site_now:
                self._site_now, self._site_ran = i, False
                self._first, self._deepened, self._reach = self.started - 1, 0, -np.inf
                probes.touched = False
                probes.last_truncated = False
            elif self._site_ran and not probes.touched:
                continue  # the site's first probe touched nothing: nothing to roll on
            if var is None:
                depth = probes.touch_depth
                if probes.touched and depth is not None and self._lines is not None:
                    new = [(i, line, Variant(0.0, 0.0)) for line in self._lines(site, depth)]
                    self.entries[self.started:self.started] = new
                continue
            plan = probes.plan_probe(site, var)
            if plan is not None:
                if not self._site_ran:
                    self._reach = probes.last_reach
                self._site_ran = True
                return plan
