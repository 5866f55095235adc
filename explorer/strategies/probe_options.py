"""Options of the guarded-probe executor (:mod:`explorer.strategies.probes`)."""

from __future__ import annotations

from dataclasses import dataclass

from explorer.runtime.options import Options

#: The Panda's slowest joints' speed limit [rad/s] (joints 1-4; 2.61 for 5-7), as its URDF
#: gives it (``tests/explorer/strategies/test_probes.py`` checks the kinematics agree): no
#: motion of the executor is commanded faster.
ARM_VELOCITY_LIMIT = 2.175


@dataclass(frozen=True)
class ProbeOptions(Options):
    """How probes move (the executor's options).

    Attributes:
        tilt: angle [rad] of the finger axis from straight down at side sites
            (tip towards the object).
        top_tilt: angle [rad] of the finger axis from straight down at top
            sites; above ``atan(friction)`` (0.46 rad for 0.5) the tip slides
            on the face instead of jamming, and the normal force has a long
            lever about the compliant joint.
        roll: extra tilt [rad] of the rolled probes, both ways.
        side: offset [m] of the side-sweep probes along the roll axis, both ways.
        psi: turn [rad] of the distal link about its own axis.
        standoff: distance [m] outside the target volume where approaches start.
        depth: how far [m] into the target volume an approach may run (less where
            the rigid bodies would leave the space they may use).
        clearance: distance [m] the arm and proximal link keep from the
            target volume and from the table.
        empty_clearance: distance [m] the arm and proximal link keep from the
            voxels of the target volume that are not Empty, where they enter it.
        tip_height: lowest height [m] of the distal link's corners above the table.
        approach_step: waypoint spacing [m] of guarded approaches.
        transfer_step: waypoint spacing [m] of transfers.
        clear_step: waypoint spacing [m] of clearing lines (they run in free
            space, mostly: the arm stops at each waypoint).
        approach_velocity: joint speed limit [rad/s] of approaches (default:
            half the context's limit).
        max_velocity: joint speed limit [rad/s] of transfers (default: the context's);
            at most :data:`ARM_VELOCITY_LIMIT`, as ``approach_velocity``.
        max_acceleration: joint acceleration limit [rad/s^2] of every path.
        sweep: after a contact the deflected link is backed off ``backoff`` [m]
            along the approach and each face of it (with ``trailing``, the faces
            that trailed too) is swept by a short guarded move tangential to the
            surface, so that the face sinks this far [m] into where its shell was
            (the contact set's free voxels); 0 disables the sweeps.
        backoff: see ``sweep`` [m].
        trailing: sweep the trailing faces too (see ``sweep``).
        touch: deflection [rad] read as the first touch (well under the
            detector's threshold, above the sensor noise).
        strain: growth [rad] of the deflection, over its least since an unguarded
            move (a back-off, a transfer) began, at which that move stops while
            a contact is detected: the finger has caught on the object, and
            going on would press it onto its joint limit. The arm then follows
            the finger (moves so that the undeflected distal link comes where the
            deflected one is, unloading the joint) and goes back to the probe's
            start from there.
        comply_limit: how many times one probe may follow the finger so.
        stroke: after an approach touches, stroke on along the face met for up to
            this far [m] (the finger's base, the tip trailing) holding the joint's
            deflection, instead of the back-off and sweeps
            (:mod:`explorer.strategies.stroking`); 0: no strokes.
        side_strokes: ``"up"`` strokes steep faces upwards, the tip trailing, as every
            other face; ``"down"`` strokes them downwards, the tip leading (the space
            below the tip is swept as it goes, so the sets the tip opens narrow, but a
            leading tip jams: measured, it pressed the finger onto its stop on a
            polyhedron and stuck on the box's side).
        stroke_speed: tangential speed [m/s] of a stroke.
        stroke_hold: deflection [rad] a stroke holds (``StrokeOptions.hold``).
        stroke_follow: how fast [rad/m] a stroke's tangent turns to follow a curved
            surface (``StrokeOptions.follow``); 0: straight strokes.
        stroke_lost: a stroke ends when the contact has been lost this long [s].
        stroke_lift: after a stroke the finger lifts this far [m] off the face.
        raster: after a stroke, up to this many more lanes of the same probe, each
            ``lane_spacing`` [m] over across the stroke (the side the strategy sets):
            lift, back over the stroke's start one lane over, press down (guarded)
            and stroke again, while the lanes stay on the target volume's face and
            the presses touch; then back to the probe's start.
        lane_spacing: see ``raster`` [m].
        blend: run each motion (but an OMPL path, whose corners are sharp) with one
            speed profile over its waypoints instead of stopping at each
            (``JointPath.blend``): the same path, in a third to half the time.
    """

    tilt: float = 0.5
    top_tilt: float = 0.9
    roll: float = 0.25
    side: float = 0.004
    psi: float = 0.0
    standoff: float = 0.012
    depth: float = 0.08
    clearance: float = 0.01
    empty_clearance: float = 0.004
    tip_height: float = 0.004
    approach_step: float = 0.004
    transfer_step: float = 0.03
    clear_step: float = 0.012
    approach_velocity: float | None = None
    max_velocity: float | None = None
    max_acceleration: float = 2.0
    sweep: float = 0.004
    backoff: float = 0.001
    trailing: bool = True
    touch: float = 0.06
    strain: float = 0.05
    comply_limit: int = 4
    stroke: float = 0.0
    side_strokes: str = "up"
    stroke_speed: float = 0.03
    stroke_hold: float = 0.3490658503988659  # 20 deg
    stroke_follow: float = 0.0
    stroke_lost: float = 0.15
    stroke_lift: float = 0.004
    blend: bool = False
    raster: int = 0
    lane_spacing: float = 0.018

    def validate(self) -> None:  # noqa: D102
        self.require_finite("tilt", "top_tilt", "roll", "psi")
        self.require_at_least(0.0, "side", "standoff", "depth", "clearance", "tip_height",
                              "sweep", "backoff", "touch", "empty_clearance",
                              "comply_limit", "stroke", "stroke_lift", "raster",
                              "stroke_follow")
        self.require_positive("lane_spacing")
        if self.side_strokes not in ("down", "up"):
            raise self._fail("side_strokes", "'down' or 'up'")
        self.require_positive("stroke_speed", "stroke_lost", "stroke_hold")
        self.require_positive("strain")
        self.require_positive("approach_step", "transfer_step", "clear_step", "max_acceleration")
        self.require_positive("approach_velocity", "max_velocity", optional=True)
        for name in ("approach_velocity", "max_velocity"):
            v = getattr(self, name)
            if v is not None and v > ARM_VELOCITY_LIMIT:
                raise self._fail(name, f"at most the arm's joint speed limit, "
                                       f"{ARM_VELOCITY_LIMIT} rad/s")
