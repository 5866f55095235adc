"""``planned``: motion choice as path planning (paper V-D) in the closed loop.

The paper casts the choice of motion as path planning: prioritise regions by a
global goal, choose motions that create and narrow contact sets, never risk a
catastrophic collision. This strategy runs the guarded probes of
:mod:`explorer.strategies.probes`, as ``scripted`` does (a probe is a straight
approach of the tilted fingertip that stops on contact, backs off and sweeps
the faces that met the surface, with the rigid bodies kept outside the target
volume or in the voxels the map has emptied), and **plans which probe comes
next and how the arm gets there**:

- **Candidates** at each decision: the probes that roll and shift the finger
  at a site whose first probe touched (narrowing that contact); **follow-up**
  sites next to every newly localized contact, along the surface's tangent
  plane estimated from the set's normal, approached against that normal (where
  the surface goes on, a probe there touches); and the next untried sites on the
  faces of the target volume (the prior, as in ``scripted``).
- **Choice**: up to 40 candidates are screened by the cost plug-in's density
  (``--cost``) at their start pose (one IK each), and those at or above
  ``forbidden`` (100) go last; the first few have their whole motion (transfer
  and approach, solved by IK) scored with the cost integrated along it over the
  current map; the cheapest runs. A cost that forbids a region with a density
  of 100 or more there keeps the finger out of it while another probe remains.
- **Transfer**: OMPL (:class:`planners.JointSpacePlanner`, under the map's
  validity: rigid links only in Empty voxels or outside the target volume, the
  distal link never in a Contact voxel) plans the arm to the probe's start with
  the same cost; its path is taken when it also keeps the whole finger outside
  the target volume or in Empty voxels at every step (a transfer moves fast, so
  the distal link does not sense its way there). Otherwise the straight Cartesian
  transfer of ``scripted`` is used.
- **Bounding surfaces**: a set still open after ``max_attempts`` probes at its
  site (every variant run, none narrowing it) is closed as a bounding surface
  (Algorithm 1, 7B).

``planning_times`` holds the wall time [s] of every decision (candidate IK,
scoring and OMPL together), reported as ``planning_time_p50_s``. Each OMPL
query ends after ``plan_checks`` iterations (``plan_time`` is only a backstop),
so an episode in a fresh process repeats byte for byte from its seed. The
strategy never reads ground truth.
"""

from __future__ import annotations

import itertools
import time
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from explorer.runtime.planning_view import SweeperMapView
from explorer.runtime.strategy import Strategy, StrategyContext, Tick
from explorer.strategies.lanes import Lanes
from explorer.strategies.layouts import face_sites, probe_variants, refined_layout, start_probes
from explorer.strategies.planned_options import DEFAULT_COST, PlannedOptions
from explorer.strategies.sites import Z_AXIS, Segment, Site, Variant
from explorer.sweeping.contact_sets import SetStatus
from explorer.sweeping.sweeper import Sweeper
from planners.costs import parse_cost
from planners.costs.base import CostContext, StateBatch
from planners.exceptions import PlannersError
from planners.map_view import MapSnapshot
from planners.objective import path_cost
from planners.planner import JointSpacePlanner, PlannerOptions
from planners.validity import ValidityOptions
from sim.control import JointPath, JointSetpoint
from sim.observation import Observation

__all__ = ["DEFAULT_COST", "PlannedOptions", "PlannedStrategy"]


class PlannedStrategy(Strategy[PlannedOptions]):
    """Guarded probes chosen by a cost over the map, transfers planned by OMPL.

    Options: :class:`PlannedOptions` (keywords or an instance). After an
    episode, ``stats`` counts the decisions and how they went.
    """

    name: ClassVar[str] = "planned"
    options_class = PlannedOptions

    def __init__(self, options: PlannedOptions | None = None, /, **values: Any) -> None:
        super().__init__(options, **values)
        self.cost = parse_cost(self.options.cost)
        self.validity = ValidityOptions()
        self.planning_times: list[float] = []
        self.stats: dict[str, int] = {}
        self._planner: JointSpacePlanner | None = None

    # ------------------------------------------------------------------ set-up
    def reset(self, ctx: StrategyContext, obs: Observation) -> None:  # noqa: D102
        o = self.options
        self._ctx = ctx
        self.probes = start_probes(ctx, obs, o)
        self._lo, self._hi = self.probes.lo, self.probes.hi
        self._sites_list = face_sites(self._lo, self._hi, o)
        if self._planner is None or self._planner.kinematics is not ctx.kinematics:
            self._planner = JointSpacePlanner(ctx.kinematics)
        self._seed = int(ctx.rng.integers(1, 2**31 - 1))
        # the rigid links may use the target volume's Empty voxels and nothing else
        # of it (the checker's own margins: covers, motion resolution, cells)
        self.validity = ValidityOptions(rigid_cell=0.002)
        self._sweeper: Sweeper | None = None
        self._view: SweeperMapView | None = None
        self._prior = [i for i in range(len(self._sites_list))]
        self._refined = 0  # denser layouts added to the prior (``refine``)
        self._followups: list[Site] = []
        self._lanes = Lanes(self._lo, self._hi, o.lane_spacing, o.follow_inset)
        self._last: tuple[Site, float] | None = None  # the last probe chosen, its lane side
        self._seen_sets: set[int] = set()
        self._visited: list[NDArray[np.float64]] = []
        self._variants_left: list[tuple[Site, Variant]] = []
        self._stale: dict[int, tuple[int, int]] = {}  # open set -> (size, decisions unchanged)
        self._contacts_seen = 0  # the executor's approach contacts at the last decision
        self._t_now = 0.0
        self._idle = 0
        self.planning_times = []
        self.stats = {"decisions": 0, "paths": 0, "ompl_paths": 0, "ompl_failed": 0,
                      "followups": 0, "prior": 0, "variants": 0, "lanes": 0, "no_candidate": 0,
                      "bounding": 0}  # fmt: skip

    # ------------------------------------------------------------------ the loop
    def next_command(self, tick: Tick, sweeper: Sweeper) -> JointPath | JointSetpoint | None:  # noqa: D102
        if self._view is None:
            self._sweeper = sweeper
            self._view = SweeperMapView(sweeper)
        self._t_now = float(tick.obs.t)
        self._collect_followups(sweeper)
        return self.probes.next_command(tick, self._next_probe, sweeper)

    def _collect_followups(self, sweeper: Sweeper) -> None:
        """Follow-up sites around every contact set localized since the last call.

        And around every patch the sweeper closed as a bounding surface (a set with a
        span: :mod:`explorer.sweeping.classify`'s radius rule), which the span rule
        would have localized.
        """
        grid = sweeper.map.grid
        for s in sweeper.sets:  # in order of opening
            if s.id in self._seen_sets or not (
                    s.status is SetStatus.LOCALIZED
                    or (s.status is SetStatus.BOUNDING and s.span is not None)):
                continue
            self._seen_sets.add(s.id)
            n = s.normal
            if n is None or not np.all(np.isfinite(n)) or s.size == 0:
                continue
            c = grid.centers(grid.unlinear(s.voxels)).mean(axis=0)
            self._visited.append(c)
            for site in self._sites_around(c, np.asarray(n, dtype=np.float64)):
                self._followups.append(site)
        if len(self._followups) > self.options.follow_limit:
            self._followups = self._followups[-self.options.follow_limit:]

    def _sites_around(self, c: NDArray[np.float64], n: NDArray[np.float64]) -> list[Site]:
        """Sites ``follow_step`` from contact ``c`` along the tangent plane of normal ``n``."""
        step = self.options.follow_step
        if n[2] > 0.7:  # a face looking up: probe it from above, as the top sites
            tangents = [np.array([1.0, 0, 0]), np.array([-1.0, 0, 0]),
                        np.array([0, 1.0, 0]), np.array([0, -1.0, 0])]  # fmt: skip
            d, top = -Z_AXIS, True
        else:
            h = n.copy()
            h[2] = 0.0
            if np.linalg.norm(h) < 1e-6:
                return []  # looking down: nothing the tilted finger can approach
            h /= np.linalg.norm(h)
            side = np.array([-h[1], h[0], 0.0])
            tangents = [side, -side, Z_AXIS, -Z_AXIS]
            d, top = -h, False
        out = []
        face_axis = int(np.argmax(np.abs(n)))
        inset = self.options.follow_inset
        for t in tangents:
            p = c + step * t
            along = [a for a in range(3) if a != face_axis]
            if any(p[a] < self._lo[a] + inset or p[a] > self._hi[a] - inset for a in along):
                continue  # off the target volume's face
            if not top and p[2] < self._lo[2] + 0.5 * step:
                continue  # too near the table for the tilted tip
            if any(np.linalg.norm(p - v) < 0.6 * step for v in self._visited):
                continue
            out.append(Site(p, d, top))
        return out

    # ------------------------------------------------------------------ decisions
    def _next_probe(self) -> list[Segment] | None:
        """Solve a few candidate probes, score them with the cost, run the cheapest."""
        if self._idle > 0:  # nothing was feasible a moment ago: wait before asking again
            self._idle -= 1
            return None
        t0 = time.perf_counter()
        self.stats["decisions"] += 1
        self._close_stuck_sets()
        pool: list[tuple[str, Site, Variant, int | None]] = []
        touched = self.probes.approach_contacts > self._contacts_seen
        if touched and self._last is not None and self.options.stroke > 0:
            site, side = self._last
            if self.options.raster == 0:
                self._lanes.touched(site, side)
            elif side == 0.0:  # the executor ran the +side lanes: propose the other side's
                self._lanes.touched(site, -1.0)
        if touched:
            pool += [("variant", s, v, None) for s, v in self._variants_left]
        pool += [("lane", s, Variant(0.0, 0.0), None) for s, _ in self._lanes.pending]
        pool += [("followup", s, Variant(0.0, 0.0), None) for s in reversed(self._followups)]
        pool += [("prior", self._sites_list[i], Variant(0.0, 0.0), i) for i in self._prior]
        context = self._cost_context()
        pool, starts = self._preselect(context, pool)
        solved: list[tuple[str, Site, Variant, int | None, list[Segment], Any]] = []
        for entry in pool:
            if len(solved) >= self.options.candidates:
                break
            kind, site, var, idx = entry
            screened = id(entry) in starts
            q_start = starts.get(id(entry))
            # a screened probe without a start configuration cannot be solved
            plan = (None if screened and q_start is None
                    else self.probes.plan_probe(site, var, q_start))
            if plan is None:
                self._drop(kind, site, var, idx)
                continue
            solved.append((kind, site, var, idx, plan, self.probes.probe_frame))
        if not solved:
            self.stats["no_candidate"] += 1
            self.planning_times.append(time.perf_counter() - t0)
            if not self._refine():
                self._idle = self.options.idle_ticks
            return None
        scores = [self._score(context, c[4]) for c in solved]
        kind, site, var, idx, plan, frame = solved[int(np.argmin(scores))]
        # the chosen probe's frame and site (solving others overwrote them)
        self.probes.probe_frame, self.probes.probe_site = frame, site
        lane_side = self._lanes.take(site) if kind == "lane" else None
        self._last = (site, lane_side or 0.0)
        self.probes.raster_side = lane_side or 1.0
        self._drop(kind, site, var, idx)
        if kind != "variant":
            variants = probe_variants(self.options.roll, self.options.side)
            self._variants_left = ([] if self.options.stroke > 0
                                   else [(site, v) for v in variants[1:]])
        self._contacts_seen = self.probes.approach_contacts
        self.stats[kind + ("s" if kind != "prior" else "")] += 1
        plan = self._ompl_transfer(context, plan)
        self.stats["paths"] += 1
        self.planning_times.append(time.perf_counter() - t0)
        return plan

    def _refine(self) -> bool:
        """Add the next denser layout's new sites to the prior; False when none is left."""
        o = self.options
        while self._refined < o.refine:
            self._refined += 1
            near = 0.5 * o.lane_spacing
            old = [s.p for s in self._sites_list]
            new = [s for s in face_sites(self._lo, self._hi, refined_layout(o, self._refined))
                   if all(np.linalg.norm(s.p - p) >= near for p in old)]
            if new:
                self._prior += list(range(len(self._sites_list), len(self._sites_list) + len(new)))
                self._sites_list += new
                self.stats["refined"] = self._refined
                return True
        return False

    def _preselect(self, context: CostContext | None,
                   pool: list[tuple[str, Site, Variant, int | None]]
                   ) -> tuple[list[tuple[str, Site, Variant, int | None]],
                              dict[int, NDArray[np.float64] | None]]:
        """Put last the candidates whose start the cost forbids (density >= ``forbidden``).

        One IK per candidate (the probe's start pose) is cheap next to solving its
        whole motion, so up to ``screen`` candidates are screened before the first
        few in pool order are solved: a cost that rules out a region (a density of
        ``forbidden`` or more there) keeps every probe that starts in it for last.
        Candidates whose start has no IK solution go last too. Returns the new
        order and, by ``id`` of each screened pool entry, its start configuration
        or None where it has none (the probes solved next reuse them).
        """
        if context is None or not pool:
            return pool, {}
        head, tail = pool[: self.options.screen], pool[self.options.screen:]
        kin = self._ctx.kinematics
        starts: dict[int, NDArray[np.float64] | None] = {}
        for entry in head:
            _, site, var, _ = entry
            start, _end = self.probes.probe_line(site, var)
            ik = kin.ik(self._ctx.finger.DISTAL, start, self.probes.q_ref)
            starts[id(entry)] = ik.q if ik.success else None
        density = np.full(len(head), np.inf)
        found = [(i, q) for i, e in enumerate(head) if (q := starts[id(e)]) is not None]
        if found:
            self.cost.bind(context)
            where = [i for i, _ in found]
            qs = np.asarray([q for _, q in found])
            density[where] = self.cost.checked_density(StateBatch(qs, context))
        ok = density < self.options.forbidden
        order = [c for c, k in zip(head, ok, strict=True) if k] + [
            c for c, k in zip(head, ok, strict=True) if not k] + tail
        return order, starts

    def _drop(self, kind: str, site: Site, var: Variant, idx: int | None) -> None:
        if kind == "prior" and idx is not None and idx in self._prior:
            self._prior.remove(idx)
        elif kind == "followup":  # by identity: sites hold arrays
            self._followups = [f for f in self._followups if f is not site]
        elif kind == "lane":
            self._lanes.take(site)
        elif kind == "variant":
            self._variants_left = [
                (s, v) for s, v in self._variants_left if not (s is site and v == var)
            ]

    def _close_stuck_sets(self) -> None:
        """Close as bounding surfaces the open sets no probe has narrowed for a while.

        A set that kept its size over ``max_attempts`` decisions in a row (every
        probe chosen meanwhile, its own site's rolls and shifts included, left it
        as it was) is ended as a bounding surface (Algorithm 1, 7B).
        """
        sw = self._sweeper
        if sw is None:
            return
        for s in sw.sets_with(SetStatus.OPEN):
            size, count = self._stale.get(s.id, (-1, 0))
            count = count + 1 if size == s.size else 0
            self._stale[s.id] = (s.size, count)
            if count >= self.options.max_attempts:
                sw.close_bounding(s.id, self._t_now)
                self.stats["bounding"] += 1

    # ------------------------------------------------------------------ cost and OMPL
    def _cost_context(self) -> CostContext | None:
        if self._view is None or self._planner is None:
            return None
        snap = MapSnapshot.of(self._view)
        return CostContext.of(self._planner.checker(snap, self.validity))

    def _score(self, context: CostContext | None, plan: list[Segment]) -> float:
        """The cost plug-in integrated along the whole motion of a probe."""
        if context is None:
            return 0.0
        path = np.concatenate([self.probes.q_ref[None, :], *(s.waypoints for s in plan)])
        self.cost.bind(context)
        return float(path_cost(self.cost, context, path, self.options.cost_resolution))

    def _ompl_transfer(self, context: CostContext | None, plan: list[Segment]
                       ) -> list[Segment]:
        """Replace the Cartesian transfer with an OMPL path when one is found and clear."""
        planner = self._planner
        if context is None or planner is None or len(plan) < 2:
            return plan
        q_goal = plan[-1].waypoints[0]
        try:
            result = planner.plan(
                context.snapshot, self.probes.q_ref, q_goal[None, :], self.cost,
                PlannerOptions(planner=self.options.planner, time_budget=self.options.plan_time,
                               seed=self._seed, validity=self.validity,
                               max_checks=self.options.plan_checks))  # fmt: skip
        except PlannersError:
            self.stats["ompl_failed"] += 1
            return plan
        if not result.found or not self._path_clear(result.path):
            self.stats["ompl_failed"] += 1
            return plan
        self.stats["ompl_paths"] += 1
        return [Segment(result.path[1:], self.probes.v_fast, False, "ompl"), plan[-1]]

    def _path_clear(self, path: NDArray[np.float64]) -> bool:
        """Every joint-space piece of ``path`` passes the transfer clearance checks.

        Checked every ``clear_step`` [rad] of the largest joint motion, so that no
        point of the finger moves more than about a millimetre between checks (OMPL
        paths may pass close by the object's box).
        """
        step = self.options.transfer_check_step
        return all(self.probes.joint_line_ok(a, b, step) for a, b in itertools.pairwise(path))

    def describe(self) -> dict[str, object]:
        """Options, the cost as parsed, ``stats`` (how the decisions went) and ``complies``.

        ``complies``: how often the finger caught on the object during a back-off
        and the arm followed it (``ProbeOptions.strain``); ``releases``, how often it
        caught once more than ``comply_limit`` allows, and the probe ended there with the
        joint unloaded instead of dragging it on; ``stalls``, how often a
        guarded move stopped on the arm's tracking error (``EpisodeConfig.stall_lag``).
        """
        d = {**super().describe(), "cost": self.cost.describe(), "stats": dict(self.stats)}
        if hasattr(self, "probes"):
            d.update(**self.probes.counts(),
                     time_by_motion={k: round(v, 3) for k, v in
                                     sorted(self.probes.time_by_kind.items())})
            if self.probes.stroking is not None:
                d.update(strokes=self.probes.stroking.stats())
        return d
