"""Motion in contact: a closed-loop pad stroke that holds the compliant joint's deflection.

The paper's experimenter stroked the finger across the object with compliance keeping
the force low (section IV). :class:`StrokeController` does that with the arm: once a
guarded approach has touched, it streams one :class:`~sim.control.JointSetpoint` per
control tick that moves the proximal link (the finger's base, rigid on the flange)

- along the stroke direction, projected on the plane of the surface normal estimate,
  at ``speed``;
- along the normal estimate in proportion to the deflection's error from ``hold``
  (pressed no faster than ``press_speed``, lifted no faster than ``lift_speed``);
- keeping its orientation (the finger's tilt is the approach's);

by damped least squares on the arm's Jacobian, from the commanded reference (not the
noisy readings), and stops after ``length`` of travel or when a limit is reached.

With ``follow``, the tangent (and the normal with it) turns towards the surface as far
as the deflection servo has to move the finger towards it: a stroke follows a curved
surface. What it does not do yet (the stroking issue's next steps): estimate the normal
from the deflection's direction or the map, wrap around convex edges, turn out of
concave corners, roll, or keep the rigid links out of space the map has not emptied (the
caller checks each setpoint: :mod:`explorer.strategies.stroking`).
Measured on the box top (``tests/explorer/strategies/test_stroke.py``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from explorer.exceptions import InvalidInputError
from explorer.runtime.options import Options
from robots.finger import FingerSpec, deflection_angle
from robots.kinematics import FingerArmKinematics
from sim.control import JointSetpoint


@dataclass(frozen=True)
class StrokeOptions(Options):
    """How a stroke moves.

    Attributes:
        speed: tangential speed [m/s] of the finger's base.
        hold: deflection [rad] held (above the detector's 15 deg onset, under the
            joint's 28.6 deg stop).
        gain: normal speed [m/s] per radian of deflection error.
        press_speed: fastest motion [m/s] towards the surface (pressing harder).
        lift_speed: fastest motion [m/s] away from it.
        lost_speed: speed [m/s] towards the surface while the deflection is under
            ``lost`` (contact lost: find it again).
        lost: deflection [rad] under which contact counts as lost.
        max_joint_velocity: per-joint speed limit [rad/s] of the streamed reference.
        damping: damped-least-squares factor [m] of the Jacobian inverse.
        orientation_gain: rate [1/s] at which orientation drift is corrected.
        follow: how fast [rad/m] the stroke's tangent turns towards the surface per
            metre of motion towards it: where the finger keeps moving towards the
            surface to hold the deflection the surface curves away, and the tangent
            (and the normal with it) turns that way, so a stroke follows a convex
            surface instead of leaving it (it never turns away: a rising surface is
            the brake's); 0 keeps the tangent it was given.
        max_turn: largest total turn [rad] of the tangent; the stroke ends there.
        brake, halt: above a deflection of ``brake`` [rad] the tangential speed falls,
            linearly, to nothing at ``halt`` (under the joint's 28.6 deg stop): where
            the surface rises faster than the finger can lift, the finger waits for
            the lift instead of being pressed onto its stop (a rigid finger).
        brake_lift_speed: fastest motion [m/s] away from the surface above ``brake``.
    """

    speed: float = 0.03
    hold: float = math.radians(20.0)
    gain: float = 0.15
    press_speed: float = 0.02
    lift_speed: float = 0.02
    lost_speed: float = 0.005
    lost: float = math.radians(5.0)
    max_joint_velocity: float = 0.29
    damping: float = 0.02
    orientation_gain: float = 2.0
    follow: float = 0.0
    max_turn: float = 1.0
    brake: float = math.radians(23.0)
    halt: float = math.radians(26.0)
    brake_lift_speed: float = 0.05

    def validate(self) -> None:  # noqa: D102
        self.require_at_least(0.0, "follow")
        self.require_positive("brake_lift_speed")
        self.require_positive("max_turn")
        self.require_positive("speed", "hold", "gain", "press_speed", "lift_speed",
                              "lost_speed", "lost", "max_joint_velocity", "damping",
                              "orientation_gain")
        if not self.lost < self.hold < self.brake < self.halt < FingerSpec().joint_limits[0][1]:
            raise InvalidInputError(
                f"StrokeOptions needs lost < hold < brake < halt < the joint's stop, got lost "
                f"{self.lost!r}, hold {self.hold!r}, brake {self.brake!r}, halt {self.halt!r} rad")


class StrokeController:
    """One closed-loop stroke at a time (see the module doc).

    Args:
        kinematics: the arm and finger kinematics.
        time_step: control tick [s].
        q_lower, q_upper: arm joint limits [rad].
        options: see :class:`StrokeOptions`.
    """

    def __init__(self, kinematics: FingerArmKinematics, time_step: float,
                 q_lower: NDArray[np.float64], q_upper: NDArray[np.float64],
                 options: StrokeOptions | None = None) -> None:
        self.kin, self.dt = kinematics, float(time_step)
        self.q_lower, self.q_upper = np.asarray(q_lower), np.asarray(q_upper)
        self.options = options or StrokeOptions()
        self.active = False
        self.travelled = 0.0

    def start(self, q_ref: ArrayLike, direction: ArrayLike, normal: ArrayLike,
              length: float) -> None:
        """Begin a stroke from the commanded reference ``q_ref`` [rad].

        ``direction``: where to stroke (world); ``normal``: the surface's outward normal
        estimate (world); ``length`` [m]: travel of the finger's base along the surface.

        Raises:
            InvalidInputError: a zero direction or normal, one along the other, or a
                length that is not positive.
        """
        d, n = (np.asarray(v, dtype=np.float64).reshape(3) for v in (direction, normal))
        if not (np.linalg.norm(n) > 0 and np.isfinite(n).all()):
            raise InvalidInputError(f"stroke normal must be a nonzero vector, got {n}")
        n = n / np.linalg.norm(n)
        t = d - (d @ n) * n
        if not (np.isfinite(t).all() and np.linalg.norm(t) > 1e-9):
            raise InvalidInputError("stroke direction must not be zero or along the normal")
        if not (math.isfinite(length) and length > 0):
            raise InvalidInputError(f"stroke length must be > 0 [m], got {length!r}")
        self.q_ref = np.asarray(q_ref, dtype=np.float64).copy()
        self.normal, self.tangent = n, t / np.linalg.norm(t)
        self.length, self.travelled, self.turned = float(length), 0.0, 0.0
        self._R0 = self.kin.link_poses(self.q_ref)[FingerSpec.PROXIMAL][:3, :3].copy()
        self.active = True

    def step(self, finger_angles: ArrayLike) -> JointSetpoint | None:
        """The setpoint for this tick from the measured deflection; None once it has ended."""
        if not self.active:
            return None
        o = self.options
        m = deflection_angle(np.asarray(finger_angles, dtype=np.float64))
        if m < o.lost:
            vn = -o.lost_speed
        else:
            lift = o.lift_speed if m < o.brake else o.brake_lift_speed
            vn = float(np.clip(o.gain * (m - o.hold), -o.press_speed, lift))
        slow = min(max((o.halt - m) / (o.halt - o.brake), 0.0), 1.0)
        v = slow * o.speed * self.tangent + vn * self.normal
        if o.follow > 0.0 and m >= o.lost and vn < 0.0:
            # pressing on to keep the contact: the surface curves away, turn towards it
            # (never away: a rising surface is the brake's, and turning the normal there
            # only keeps the finger pressed)
            a = -o.follow * vn * self.dt
            t, n = self.tangent, self.normal
            self.tangent = math.cos(a) * t - math.sin(a) * n
            self.normal = math.sin(a) * t + math.cos(a) * n
            self.turned += a
            if abs(self.turned) > o.max_turn:
                self.active = False
                return None
        T = self.kin.link_poses(self.q_ref)[FingerSpec.PROXIMAL]
        Re = self._R0 @ T[:3, :3].T  # orientation error (small): its axis-angle vector
        w = 0.5 * np.array([Re[2, 1] - Re[1, 2], Re[0, 2] - Re[2, 0], Re[1, 0] - Re[0, 1]])
        J = self.kin.frame_jacobian(FingerSpec.PROXIMAL, self.q_ref)[:, :7]
        twist = np.concatenate([v, o.orientation_gain * w])
        lam2 = o.damping * o.damping
        qd = J.T @ np.linalg.solve(J @ J.T + lam2 * np.eye(6), twist)
        scale = float(np.max(np.abs(qd))) / o.max_joint_velocity
        if scale > 1.0:
            qd = qd / scale
            v = v / scale
        q = self.q_ref + qd * self.dt
        if np.any(q < self.q_lower) or np.any(q > self.q_upper):
            self.active = False  # a joint limit: the stroke ends here
            return None
        self.q_ref = q
        self.travelled += float(abs(v @ self.tangent)) * self.dt
        if self.travelled >= self.length:
            self.active = False
        return JointSetpoint(q, qd, max_velocity=o.max_joint_velocity * 1.01)
