"""Guarded probes of the fingertip: the motion executor that strategies compose.

A **probe** at a :class:`Site` (a point on the target volume's boundary and the
direction to approach it) runs, in one finger pose (:class:`Variant`), as a list of
:class:`Segment`: a transfer to a start ``standoff`` outside the target volume, then a
guarded straight-line approach of the tilted fingertip that stops on the
detector's contact flag. On contact the finger backs off to just short of the
contact and sweeps each face of the distal link that led into it (short guarded
moves tangential to the surface: the voxels in front of that face, the contact
set's free part, come inside the finger), then returns. A probe that touches
nothing goes back the way it came. A **clearing line** (a site with ``end``)
runs the finger held straight down from ``p`` to ``end``, guarded the same way.

Safety by construction: every commanded configuration keeps the rigid bodies
(arm and proximal link) ``clearance`` outside the target volume, or in voxels
the map has emptied, and above the table (:class:`~.motions.Clearance`); only
the compliant distal link ever enters unexplored space, tilted so that its far
part touches first. Nothing is known of the object but the target and the map.

:class:`ProbeExecutor` plans probes (:meth:`~ProbeExecutor.plan_probe`) and runs
them tick by tick (:meth:`~ProbeExecutor.next_command`); which probe comes next
is the strategy's, asked through a callback.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from explorer.runtime.planning_view import SweeperMapView
from explorer.runtime.strategy import StrategyContext, Tick
from explorer.strategies.caught import comply, release
from explorer.strategies.lanes import lean_of
from explorer.strategies.motions import (
    Clearance,
    decimate,
    distal_pose,
    line_waypoints,
    sweep_moves,
)
from explorer.strategies.probe_options import ProbeOptions
from explorer.strategies.sites import (
    Z_AXIS,
    Segment,
    Site,
    Variant,
    finger_rotation,
    roll_axis,
    shifted,
)
from explorer.strategies.stroking import stroke_phase, stroke_tick
from explorer.sweeping.sweeper import Sweeper
from planners.map_view import MapSnapshot
from robots.finger import FingerSpec, deflection_angle
from sim.control import JointPath, JointSetpoint
from sim.observation import Observation

#: Control ticks a guarded move waits for a contact to release before it is skipped.
WAIT_TICKS = 240

#: Plans the next probe (its segments), or None when there is none now.
NextProbe = Callable[[], list[Segment] | None]


#: How far [rad] past a joint limit a waypoint may lie and be moved onto it: the arm's
#: readings, where a motion starts, are the true angle plus noise (the ``paper`` preset
#: bounds it by 1e-4 rad), and the arm may rest on a limit. Farther out is a planning
#: error, left for the world to refuse.
READING_SLACK = 1e-3


class ProbeExecutor:
    """Plans guarded probes and runs them tick by tick (see the module doc).

    Args:
        options: how probes move.

    Attributes:
        touched: the probe running now has met something (the strategy may clear it).
        last_truncated, last_reach: whether the last probe planned was cut short
            (its rigid bodies would have left the space they may use), and how far
            [m] along its direction its distal link reaches at the end.
        touch_depth: since ``touched`` was last cleared, the farthest [m] along the
            approach direction the deflected distal link reached at a contact (the
            surface met, as the sensors and kinematics place it), or None.
        approach_contacts: contacts detected on approaches since :meth:`reset`.
        complies: times since :meth:`reset` that an unguarded move caught the finger
            on something and the arm followed the finger (``ProbeOptions.strain``).
        stalls: guarded moves since :meth:`reset` stopped on a contact the arm's
            tracking error sensed (``Tick.stalled``; ``EpisodeConfig.stall_lag``).
        probe_frame: ``(start pose, approach direction, roll axis)`` of the last
            probe planned; the back-off and the sweeps after a contact use it.
        q_ref: the arm configuration [rad] the last commanded motion ends at.
    """

    def __init__(self, options: ProbeOptions) -> None:
        self.options = options
        self._touched = False
        self.touch_depth: float | None = None
        self.last_truncated = False
        self.last_reach = -np.inf
        self.approach_contacts = 0
        self.probe_frame: tuple[NDArray, NDArray, NDArray] | None = None
        self.probe_site: Site | None = None

    # ------------------------------------------------------------------ set-up
    def reset(self, ctx: StrategyContext, obs: Observation, lo: NDArray[np.float64],
              hi: NDArray[np.float64]) -> None:
        """Start an episode; ``lo``, ``hi`` [m]: corners of the target volume."""
        o = self.options
        self.ctx = ctx
        self.lo, self.hi = lo, hi
        self.clear = Clearance(ctx.kinematics, lo, hi, o.clearance, ctx.table_z,
                               o.empty_clearance)
        spec = ctx.finger
        self._tip_offset = spec.tip_distance - float(spec.distal_pose[2, 3])
        self.tip = np.array([0.0, 0.0, self._tip_offset, 1.0])  # in the distal shape frame
        self.v_fast = o.max_velocity or ctx.max_joint_velocity
        self.v_slow = o.approach_velocity or 0.5 * ctx.max_joint_velocity
        self.q_ref = np.asarray(obs.q_arm, dtype=np.float64).copy()
        self._plan: list[Segment] = []
        self._current: Segment | None = None
        self._defl_now = self._defl0 = self._defl_min = 0.0
        self._complied = 0  # times the running probe followed the finger
        self.complies = self.stalls = self.releases = 0
        self._emptied = 1  # voxels emptied since the map was last read
        self.touched = False
        self.approach_contacts = 0
        self.probe_frame = None
        self.stroking = stroke_phase(ctx, self.clear, o)  # None without strokes
        self.stroke_normal = self.stroke_q0 = self.stroke_back = np.zeros(3)
        self.raster_side, self.raster_done, self.raster_offset = 1.0, 0, np.zeros(3)
        self.time_by_kind: dict[str, float] = {}  # simulated time [s] by motion kind
        self._waited = 0  # ticks the next guarded move has waited for a release

    @property  # see the class doc; clearing it forgets touch_depth
    def touched(self) -> bool:  # noqa: D102
        return self._touched

    @touched.setter
    def touched(self, value: bool) -> None:
        self._touched = bool(value)
        if not value:
            self.touch_depth = None

    @property
    def idle(self) -> bool:
        """No motion is running or planned."""
        return self._current is None

    # ------------------------------------------------------------------ geometry
    def probe_line(self, site: Site, var: Variant) -> tuple[NDArray, NDArray]:
        """Start and end poses (distal shape frame) of a probe's approach."""
        o = self.options
        d = site.d
        if site.end is not None:
            a = -Z_AXIS
            e = np.cross(d, Z_AXIS) if abs(d[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
        elif site.top:
            h = lean_of(site, self.lo, self.hi)
            beta = o.top_tilt + var.roll
            a = np.cos(beta) * d + np.sin(beta) * h  # tip leans outwards, arm over the object
            e = np.cross(h, Z_AXIS)
        else:
            beta = o.tilt + var.roll
            a = np.cos(beta) * (-Z_AXIS) + np.sin(beta) * d  # tip leads towards the object
            e = np.cross(d, Z_AXIS)
        e = e / np.linalg.norm(e)
        # The distal link is square in section: of the four equivalent turns about its
        # axis, take the one nearest the present orientation (least wrist motion).
        R_now = distal_pose(self.ctx.kinematics, self.q_ref)[:3, :3]
        R = min((finger_rotation(a, e, o.psi + k * np.pi / 2) for k in range(4)),
                key=lambda Rk: float(np.trace(Rk.T @ R_now)) * -1.0)
        p = site.p + var.side * e
        t0 = p - o.standoff * d if site.end is None else site.p
        t1 = p + o.depth * d if site.end is None else site.end
        T0, T1 = np.eye(4), np.eye(4)
        T0[:3, :3] = T1[:3, :3] = R
        T0[:3, 3] = t0 - self._tip_offset * a
        T1[:3, 3] = t1 - self._tip_offset * a
        return T0, T1

    def safe_height(self) -> float:
        """Height [m] of the distal frame above which it clears the target in any orientation."""
        lo, hi = self.ctx.finger.distal.local_bounds()
        return float(self.hi[2] + 0.01 + np.linalg.norm(hi - lo) / 2)

    # ------------------------------------------------------------------ planning
    def plan_probe(self, site: Site, var: Variant, q_start: NDArray | None = None
                   ) -> list[Segment] | None:
        """Transfer and guarded approach of a probe; ``q_start``: its start's IK, if known."""
        o = self.options
        kin = self.ctx.kinematics
        T0, T1 = self.probe_line(site, var)
        if q_start is None:
            start_ik = kin.ik(FingerSpec.DISTAL, T0, self.q_ref)
            if not start_ik.success:
                return None
            q_start = start_ik.q
        step = o.approach_step if site.end is None else o.clear_step
        approach = line_waypoints(kin, T0, T1, q_start, step)
        if approach is None or not self.clear.rigid_ok(approach[0]):
            return None
        n_ok = 1
        for q in approach[1:]:
            T = distal_pose(kin, q)
            if not (self.clear.rigid_ok(q) and self.clear.distal_above_table(T, o.tip_height)):
                break
            n_ok += 1
        self.last_truncated, approach = n_ok < len(approach), approach[:n_ok]
        T_end = distal_pose(kin, approach[-1])  # how far it reaches, for a rerun
        self.last_reach = float(np.max(self.clear.distal_corners(T_end) @ site.d))
        if n_ok < 3:
            return None
        if (transfer := self._plan_transfer(distal_pose(kin, self.q_ref), T0, approach[0])) is None:
            return None
        self.probe_frame = (T0, site.d, roll_axis(T0, site))
        self.probe_site = site
        self._complied = 0
        kind = "approach" if site.end is None else "clear"
        return [*transfer, Segment(approach, self.v_slow, True, kind)]

    def _plan_transfer(self, Tc: NDArray, Ts: NDArray, q_goal: NDArray) -> list[Segment] | None:
        kin = self.ctx.kinematics
        step = self.options.transfer_step
        if self.joint_line_ok(self.q_ref, q_goal):
            return [Segment(q_goal[None, :], self.v_fast, False)]
        direct = line_waypoints(kin, Tc, Ts, self.q_ref, step / 3)
        if direct is not None and self.transfer_ok(direct):
            return [Segment(direct, self.v_fast, False)]
        z_safe = max(self.safe_height(), Tc[2, 3], Ts[2, 3])
        Tu, Ta = Tc.copy(), Ts.copy()
        Tu[2, 3] = z_safe
        Ta[2, 3] = z_safe
        segs: list[Segment] = []
        q = self.q_ref
        for A, B in ((Tc, Tu), (Tu, Ta), (Ta, Ts)):
            w = line_waypoints(kin, A, B, q, step)
            if w is None or not self.transfer_ok(w):
                if len(segs) == 1 and self.joint_line_ok(q, q_goal, step=0.005):
                    # lifted clear of the box, the arm can turn straight to the goal
                    # (the Cartesian leg can fail on a branch of the IK)
                    return [segs[0], Segment(q_goal[None, :], self.v_fast, False)]
                return None
            w = decimate(q, w, self.joint_line_ok)
            segs.append(Segment(w, self.v_fast, False))
            q = w[-1]
        return segs

    def joint_line_ok(self, q0: NDArray, q1: NDArray, step: float = 0.02) -> bool:
        """Whether the straight joint-space line is a safe transfer (checked every ``step``)."""
        n = max(1, int(np.ceil(float(np.max(np.abs(q1 - q0))) / step)))
        return self.transfer_ok(q0 + np.linspace(0.0, 1.0, n + 1)[:, None] * (q1 - q0))

    def transfer_ok(self, w: NDArray) -> bool:
        """Whether every configuration of ``w`` (n, 7) keeps the whole finger off the box."""
        kin = self.ctx.kinematics
        for q in w:
            T = distal_pose(kin, q)
            if not (self.clear.rigid_ok(q) and self.clear.distal_clear(T, 0.002, q)
                    and self.clear.distal_above_table(T, self.options.tip_height)):
                return False
        return True

    # ------------------------------------------------------------------ the loop
    def _on_contact(self, seg: Segment, q: NDArray, obs: Observation) -> JointPath:
        """Back off to just short of the contact, then sweep the faces that led into it.

        The contact's depth along the approach direction ``d`` is read from the
        deflected distal link (whose surface touches the object); the undeflected
        finger is backed off to ``backoff`` [m] short of it. From there each face of
        the distal link that led into the contact (or ran parallel to the motion)
        is swept by a short guarded move tangential to the face met: the voxels
        in front of that face (the contact set's free part) come inside the finger.
        """
        o = self.options
        w = seg.waypoints
        k = int(np.argmin(np.max(np.abs(w - q), axis=1)))
        back = np.vstack([q[None], w[: max(k, 1)][::-1]])  # from here, never ahead first
        self.touched = True
        if seg.kind == "approach":
            self.approach_contacts += 1
        rest, self._plan = self._plan, []
        assert self.probe_frame is not None
        T0, d, _ = self.probe_frame
        kin = self.ctx.kinematics
        T_def = kin.link_poses(q, obs.finger_angles)[FingerSpec.DISTAL]
        reach = float(np.max(self.clear.distal_corners(T_def) @ d))
        self.touch_depth = reach if self.touch_depth is None else max(self.touch_depth, reach)
        if seg.kind in ("approach", "press") and self.stroking is not None:
            # stop where the arm is, then stroke on (explorer.strategies.stroking)
            if seg.kind == "approach":
                self.raster_done, self.raster_offset = 0, np.zeros(3)
            self.stroke_normal, self.stroke_back = -d, back
            return self.send(Segment(q[None, :], self.v_slow, False, "settle"))
        if seg.kind == "approach" and o.sweep > 0:
            # the deflected link as it touches, backed off along d: its shells hold the set
            T_now = distal_pose(kin, q)
            over = float(np.max(self.clear.distal_corners(T_now) @ d)
                         - np.max(self.clear.distal_corners(T_def) @ d))
            # first straight back along d (the finger relaxes in free space), then turn
            Tr = shifted(T_now, -(max(over, 0.0) + 2.0 * o.backoff) * d)
            Tb = shifted(T_def, -o.backoff * d)
            poses, guarded = [Tr, Tb], [False, True]
            for t in sweep_moves(o, Tb, d):
                poses += [shifted(Tb, t), Tb]
                guarded += [True, False]
            poses.append(T0)
            guarded.append(False)
            plan = self.plan_lines(q, poses, guarded)
            if plan is not None:
                plan[1].kind = "sweep"
                self._plan = plan[1:]
                return self.send(plan[0])
        if seg.kind == "sweep":
            # back to where the sweep started and carry on with the rest of the plan
            self._plan = rest[1:] if rest and not rest[0].guarded else rest
            return self.send(Segment(back, self.v_slow, False))
        self._plan = []
        return self.send(Segment(back, self.v_slow, False))

    def counts(self) -> dict[str, int]:
        """How often a probe followed a caught finger, released one, and stalled."""
        return {"complies": self.complies, "releases": self.releases, "stalls": self.stalls}

    def set_plan(self, plan: list[Segment]) -> None:
        """Run ``plan`` once the motion now running ends."""
        self._plan = plan

    def plan_lines(self, q0: NDArray, poses: list[NDArray], guarded: list[bool]
                    ) -> list[Segment] | None:
        """Straight lines from ``q0`` through ``poses`` (rigid bodies kept clear)."""
        kin = self.ctx.kinematics
        o = self.options
        segs, q = [], q0
        for T, g in zip(poses, guarded, strict=True):
            w = line_waypoints(kin, distal_pose(kin, q), T, q, o.approach_step)
            if w is None or not all(self.clear.rigid_ok(x) and self.clear.distal_above_table(
                    distal_pose(kin, x), o.tip_height) for x in w):
                return None
            segs.append(Segment(w, self.v_slow, g, "sweep" if g else ""))
            q = w[-1]
        return segs

    def send(self, seg: Segment) -> JointPath:
        """Start ``seg`` now (the command to return this tick)."""
        self._defl_min = self._defl_now
        if seg.guarded:
            self._defl0 = self._defl_now
        # a motion that starts from the arm's readings may start a reading's noise past
        # a joint limit, where the arm cannot be: start it on the limit instead
        lo, hi = self.ctx.q_lower, self.ctx.q_upper
        w = seg.waypoints
        if np.any(w < lo) or np.any(w > hi):
            near = (w >= lo - READING_SLACK) & (w <= hi + READING_SLACK)
            if near.all():
                seg.waypoints = np.clip(w, lo, hi)
        self._current = seg
        self.q_ref = seg.waypoints[-1].copy()
        path = JointPath(seg.waypoints, max_velocity=seg.velocity,
                         max_acceleration=self.options.max_acceleration,
                         blend=self.options.blend and seg.kind != "ompl")
        return path

    def next_command(self, tick: Tick, next_probe: NextProbe,
                     sweeper: Sweeper | None = None) -> JointPath | JointSetpoint | None:
        """The command for this tick; once the running probe ends, ``next_probe()`` plans one.

        With ``sweeper``, its map is read before each probe is planned. Returns a
        new path, or None (carry on; also when nothing is left to run).
        """
        self._defl_now = defl = deflection_angle(tick.obs.finger_angles)
        self._emptied += tick.update.emptied
        seg = self._current
        kind = "stroke" if self.stroking is not None and self.stroking.active else (
            "idle" if seg is None else seg.kind or ("guarded" if seg.guarded else "transfer"))
        self.time_by_kind[kind] = self.time_by_kind.get(kind, 0.0) + self.ctx.time_step
        q = np.asarray(tick.obs.q_arm, dtype=np.float64)
        self._defl_min = min(self._defl_min, defl)
        if self.stroking is not None and (cmd := stroke_tick(self, tick, seg)) is not None:
            return cmd
        if (seg is not None and not seg.guarded
                and seg.kind not in ("comply", "retrace", "release")
                and tick.in_contact
                and defl > self._defl_min + self.options.strain):
            # caught on the object: pressing on would bend the joint to its stop
            path = comply(self, q, tick.obs)
            return path if path is not None else release(self, q, tick.obs)
        if seg is not None and seg.kind == "sweep" and not tick.in_contact and (
                defl > self._defl0 + self.options.touch):
            # a sweep stops at the first touch: pressing on would only risk the finger
            return self._on_contact(seg, q, tick.obs)
        if seg is not None and seg.guarded and tick.in_contact:
            # tick.stalled: blocked where the joint cannot see the push; the arm's
            # tracking error does (a real arm's proprioception)
            self.stalls += tick.stalled
            return self._on_contact(seg, q, tick.obs)
        if seg is not None and not tick.path_done:
            return None
        if self._plan:
            nxt = self._plan.pop(0)
            if nxt.guarded and tick.in_contact:
                self._waited += 1
                if self._waited < WAIT_TICKS:
                    self._plan.insert(0, nxt)
                    return None
                # the contact does not release: skip the guarded moves, take the way back
                while self._plan and self._plan[0].guarded:
                    self._plan.pop(0)
                if not self._plan:
                    return None
                nxt = self._plan.pop(0)
            self._waited = 0
            return self.send(nxt)
        if seg is not None and seg.guarded and (
                seg.kind != "clear" or not self.transfer_ok(seg.waypoints[-1:])):
            # no contact on the whole approach: go back the way it came (a clearing
            # line too, where it ends too close beside the box for a transfer)
            if defl > self._defl0 + self.options.touch:
                # bent by a touch under the detector's threshold: the finger may be
                # wedged (measured: pinched between two faces, 9 degrees); retrace at
                # the approach's speed, not followed as a catch would be
                return self.send(Segment(seg.waypoints[::-1], self.v_slow, False, "retrace"))
            return self.send(Segment(seg.waypoints[::-1], self.v_fast, False))
        if sweeper is not None and self._emptied:  # the rigid bodies may use what was emptied
            self.clear.update_map(MapSnapshot.of(SweeperMapView(sweeper)))
            self._emptied = 0
        plan = next_probe()
        if plan is None:
            self._current = None
            return None
        self._plan = plan
        return self.send(self._plan.pop(0))
