"""A probe's stroke: after the approach touches, the finger strokes on along the surface.

:class:`~explorer.strategies.probes.ProbeExecutor` runs one when ``ProbeOptions.stroke``
is set. The stroke is the paper's experiment (section IV: the finger stroked across the
object, compliance keeping the force low) in closed loop, by
:class:`~explorer.strategies.stroke.StrokeController`:

1. **settle**: the arm stops where it was when the contact was sensed (its reference
   comes back to the measured angles), so the streamed stroke starts from a reference
   the arm is at;
2. **stroke**: one :class:`~sim.control.JointSetpoint` per tick holds the joint's
   deflection while the finger's base moves along the face met, the tip trailing
   (the base moves against the finger axis' lean in the face's plane: dragged, not
   pushed, so the tip does not dig in). The normal is the approach's reversed (right
   on faces square to the approach, the target volume's). The stroke ends after
   ``stroke`` [m] of travel, when the contact has been lost for ``stroke_lost`` [s]
   (an edge passed), or before any tick whose configuration would take a rigid body
   out of the space it may use (the target volume's outside and its Empty voxels) or
   the distal link under ``tip_height`` over the table;
3. the executor then lifts the finger off along the normal and takes it back to the
   probe's start shifted by how far the stroke went.

Nothing here reads ground truth: the deflection, the kinematics and the map's
clearance checks are all it uses.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol

import numpy as np
from numpy.typing import NDArray

from explorer.strategies.lanes import across, inside_face
from explorer.strategies.motions import Clearance, distal_pose
from explorer.strategies.sites import Z_AXIS, Segment, shifted
from explorer.strategies.stroke import StrokeController, StrokeOptions
from robots.finger import deflection_angle
from robots.kinematics import FingerArmKinematics
from sim.control import JointPath, JointSetpoint

if TYPE_CHECKING:
    from explorer.runtime.strategy import StrategyContext, Tick
    from explorer.strategies.probe_options import ProbeOptions
    from explorer.strategies.sites import Site


class StrokeHost(Protocol):
    """What a stroke needs of :class:`explorer.strategies.probes.ProbeExecutor`."""

    options: ProbeOptions
    ctx: StrategyContext
    lo: NDArray[np.float64]
    hi: NDArray[np.float64]
    v_slow: float
    v_fast: float
    q_ref: NDArray[np.float64]
    stroking: StrokePhase | None
    stroke_normal: NDArray[np.float64]
    stroke_q0: NDArray[np.float64]
    stroke_back: NDArray[np.float64]
    probe_frame: tuple[NDArray, NDArray, NDArray] | None
    probe_site: Site | None
    raster_side: float
    raster_done: int
    raster_offset: NDArray[np.float64]

    def plan_lines(self, q0: NDArray, poses: list[NDArray], guarded: list[bool]
                   ) -> list[Segment] | None:
        """Straight lines from ``q0`` through ``poses``, or None."""

    def set_plan(self, plan: list[Segment]) -> None:
        """Run ``plan`` after the motion now running."""

    def send(self, seg: Segment) -> JointPath:
        """Start ``seg`` now."""

#: Keep every this many stroke ticks' configuration, for going back the way it came.
TRACE_EVERY = 12


def stroke_direction(T: NDArray[np.float64], normal: NDArray[np.float64]
                     ) -> NDArray[np.float64] | None:
    """Where the base moves so that the tip trails: against the finger axis' lean.

    ``T``: the distal link's pose (its z axis points to the tip); ``normal``: the
    surface's outward unit normal. None when the finger is square to the surface.
    """
    a = T[:3, 2]
    lean = a - (a @ normal) * normal
    n = float(np.linalg.norm(lean))
    return None if n < 1e-3 else -lean / n


class StrokePhase:
    """The running stroke of a probe, if any (see the module doc).

    Args:
        kinematics: the arm and finger kinematics.
        clear: the executor's clearance checks (rigid bodies, table).
        time_step: control tick [s].
        q_lower, q_upper: arm joint limits [rad].
        options: the controller's options.
        lost_time: contact lost this long [s] ends the stroke.
        tip_height: lowest height [m] of the distal link's corners over the table.
    """

    def __init__(self, kinematics: FingerArmKinematics, clear: Clearance, time_step: float,
                 q_lower: NDArray[np.float64], q_upper: NDArray[np.float64],
                 options: StrokeOptions, lost_time: float, tip_height: float) -> None:
        self.kin, self.clear = kinematics, clear
        self.controller = StrokeController(kinematics, time_step, q_lower, q_upper, options)
        self.lost_ticks = max(1, round(lost_time / time_step))
        self.tip_height = tip_height
        self.active = False
        self.strokes = 0  # strokes started
        self.travelled_total = 0.0  # tangential travel [m] of every stroke
        self.time_total = 0.0  # time [s] spent stroking
        self.ended_by: dict[str, int] = {"length": 0, "lost": 0, "clearance": 0, "limit": 0,
                                         "turn": 0}
        self.retraces = 0  # strokes whose way back was the way they came
        self._dt = time_step

    def start(self, q_ref: NDArray[np.float64], normal: NDArray[np.float64],
              length: float, down: bool = False) -> bool:
        """Start stroking from reference ``q_ref`` [rad] on a face of outward ``normal``.

        With ``down``, a steep face (normal within 60 deg of horizontal) is stroked
        downwards instead (the tip leading). False (nothing started) when the finger
        is square to the face.
        """
        T = distal_pose(self.kin, q_ref)
        t = stroke_direction(T, normal)
        if t is None:
            return False
        if down and abs(float(normal[2])) < 0.5:
            t = -(Z_AXIS - float(Z_AXIS @ normal) * normal)
            t /= float(np.linalg.norm(t))
        self.controller.start(q_ref, t, normal, length)
        self.q_start = np.asarray(q_ref, dtype=np.float64).copy()
        self.q_ref = self.q_start.copy()
        self.trace = [self.q_start.copy()]
        self._lost = self._ticks = 0
        self.active = True
        self.strokes += 1
        return True

    def step(self, finger_angles: NDArray[np.float64]) -> JointSetpoint | None:
        """The setpoint of this tick; None once the stroke has ended (at ``q_ref``)."""
        if not self.active:
            return None
        c = self.controller
        lost = deflection_angle(np.asarray(finger_angles)) < c.options.lost
        self._lost = self._lost + 1 if lost else 0
        if self._lost >= self.lost_ticks:
            self._end("lost")
            return None
        before = c.travelled
        sp = c.step(finger_angles)
        if sp is None:
            self._end("length" if c.travelled >= c.length else
                      "turn" if abs(c.turned) > c.options.max_turn else "limit")
            return None
        if not (self.clear.rigid_ok(sp.q)
                and self.clear.distal_above_table(distal_pose(self.kin, sp.q), self.tip_height)):
            c.active = False
            c.q_ref = self.q_ref  # the tick not taken
            self._end("clearance")
            return None
        self.q_ref = sp.q.copy()
        self._ticks += 1
        if self._ticks % TRACE_EVERY == 0:
            self.trace.append(self.q_ref.copy())
        self.travelled_total += c.travelled - before
        self.time_total += self._dt
        return sp

    def _end(self, why: str) -> None:
        self.active = False
        self.ended_by[why] += 1

    def stats(self) -> dict[str, object]:
        """JSON-ready: strokes, travel [m], time [s], mean speed [m/s], how they ended."""
        return {"strokes": self.strokes, "travelled_m": self.travelled_total,
                "time_s": self.time_total,
                "mean_speed_m_s": (self.travelled_total / self.time_total
                                   if self.time_total > 0 else None),
                "ended_by": dict(self.ended_by), "retraces": self.retraces}


def stroke_phase(ctx: StrategyContext, clear: Clearance, o: ProbeOptions) -> StrokePhase | None:
    """The stroke phase ``o`` asks for (None when ``o.stroke`` is 0)."""
    if o.stroke <= 0:
        return None
    return StrokePhase(ctx.kinematics, clear, ctx.time_step, ctx.q_lower, ctx.q_upper,
                       StrokeOptions(speed=o.stroke_speed, follow=o.stroke_follow,
                                     hold=o.stroke_hold),
                       o.stroke_lost, o.tip_height)


def stroke_tick(ex: StrokeHost, tick: Tick, seg: Segment | None
                ) -> JointPath | JointSetpoint | None:
    """The executor's command this tick if a stroke is settling or running, else None.

    Once the settle motion has ended the stroke starts; when it ends, the lift and
    the way back are sent.
    """
    st = ex.stroking
    assert st is not None
    if not st.active:
        if seg is None or seg.kind != "settle" or not tick.path_done:
            return None
        q0 = seg.waypoints[-1].copy()
        ex.stroke_q0 = q0
        if not st.start(q0, ex.stroke_normal, ex.options.stroke,
                        ex.options.side_strokes == "down"):
            return after_stroke(ex, q0)
    sp = st.step(np.asarray(tick.obs.finger_angles))
    if sp is not None:
        ex.q_ref = sp.q.copy()
        return sp
    return after_stroke(ex, st.q_ref)


#: How far [m] past the last stroke's contact, along the face's inward normal, a
#: raster's press looks for the next lane's surface.
PRESS_DEPTH = 0.02


def lift_height(ex: StrokeHost) -> float:
    """How far [m] a finger lifts off the face after a stroke: clear of it once straight.

    The arm's reference holds the finger bent by ``hold`` against the face: the
    straight finger at that reference reaches about ``tip_distance * sin(hold)``
    past the face, and ``stroke_lift`` more clears it.
    """
    assert ex.stroking is not None
    hold = ex.stroking.controller.options.hold
    return float(ex.ctx.finger.tip_distance * np.sin(hold) + ex.options.stroke_lift)


def next_lane(ex: StrokeHost, q: NDArray[np.float64]) -> list[Segment] | None:
    """The raster's next lane from the stroke that ended at ``q``, or None.

    Lift, back over this stroke's start one lane over (guarded), press down
    (guarded), and, should the press touch nothing, back to the probe's start one
    lane over. None when the raster is done, the lane leaves the target volume's
    face, or the rigid bodies would leave their space.
    """
    o, site = ex.options, ex.probe_site
    if ex.raster_done >= o.raster or site is None or ex.probe_frame is None:
        return None
    e = ex.raster_side * across(site, ex.lo, ex.hi)
    offset = ex.raster_offset + o.lane_spacing * e
    if not inside_face(site.p + offset, site, ex.lo, ex.hi, o.lane_spacing / 2):
        return None
    n, kin = ex.stroke_normal, ex.ctx.kinematics
    T = distal_pose(kin, q)
    up = lift_height(ex)
    T_over = shifted(distal_pose(kin, ex.stroke_q0), up * n + o.lane_spacing * e)
    T_press = shifted(T_over, -(up + PRESS_DEPTH) * n)
    plan = ex.plan_lines(q, [shifted(T, up * n), T_over, T_press,
                             shifted(ex.probe_frame[0], offset)], [False, True, True, False])
    if plan is None:
        return None
    plan[0].kind, plan[1].kind, plan[2].kind, plan[3].kind = "lift", "press", "press", "return"
    plan[3].velocity = ex.v_fast
    ex.raster_done += 1
    ex.raster_offset = offset
    return plan


def after_stroke(ex: StrokeHost, q: NDArray[np.float64]) -> JointPath:
    """The raster's next lane, or lift off the face and back to the probe's start.

    The start is shifted by the stroke (and the lanes). Where that leaves the rigid
    bodies' space, back the way the stroke came (the arm was there) and then the
    approach's way out.
    """
    assert ex.probe_frame is not None and ex.stroking is not None
    lane = next_lane(ex, q)
    if lane is not None:
        ex.set_plan(lane[1:])
        return ex.send(lane[0])
    T0 = ex.probe_frame[0]
    n, kin = ex.stroke_normal, ex.ctx.kinematics
    T = distal_pose(kin, q)
    dp = T[:3, 3] - distal_pose(kin, ex.stroke_q0)[:3, 3]
    dp -= (dp @ n) * n
    plan = ex.plan_lines(q, [shifted(T, lift_height(ex) * n),
                             shifted(T0, dp + ex.raster_offset)], [False, False])
    if plan is not None:
        plan[0].kind, plan[1].kind = "lift", "return"
        plan[1].velocity = ex.v_fast  # off the face, on the way out: the rigid bodies checked
    else:
        ex.stroking.retraces += 1
        back = np.vstack([q[None, :], np.asarray(ex.stroking.trace[::-1]), ex.stroke_back])
        plan = [Segment(back, ex.v_slow, False, "retrace")]
    ex.set_plan(plan[1:])
    return ex.send(plan[0])
