"""Joint-space path tracking with velocity and acceleration limits.

A :class:`JointPath` is a list of arm waypoints. The reference moves along the
straight joint-space segments between them with a trapezoidal speed profile
per segment (stopping at every waypoint), so no joint exceeds
``max_velocity`` [rad/s] or ``max_acceleration`` [rad/s^2]. A ``blend`` path
has one trapezoidal profile over its whole length instead (measured along the
path in the largest joint's angle), so it stops only at its ends: at a waypoint
the direction turns at speed, which suits a densely sampled line (a Cartesian
line solved by IK, whose joint-space pieces are nearly collinear) and not a path
with sharp corners. Slow, smooth motion is what the paper's contact detection
needs: hand accelerations must not deflect the finger.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from sim.exceptions import CommandError

#: Default joint speed limit [rad/s] (the Panda allows 2.2-2.6: this is deliberately slow).
DEFAULT_MAX_VELOCITY = 0.3
#: Default joint acceleration limit [rad/s^2].
DEFAULT_MAX_ACCELERATION = 1.0


@dataclass(frozen=True, eq=False)
class JointPath:
    """Command: follow ``waypoints`` (n, 7) [rad] from the current reference.

    Attributes:
        waypoints: arm configurations to pass through, in order.
        max_velocity: per-joint speed limit [rad/s].
        max_acceleration: per-joint acceleration limit [rad/s^2] (of the profile;
            with ``blend``, the turns at the waypoints add to it).
        blend: one speed profile over the whole path, no stop at the waypoints.

    """

    waypoints: NDArray[np.float64] = field(repr=False)
    max_velocity: float = DEFAULT_MAX_VELOCITY
    max_acceleration: float = DEFAULT_MAX_ACCELERATION
    blend: bool = False

    def __post_init__(self) -> None:
        w = np.array(self.waypoints, dtype=np.float64, copy=True)
        if w.ndim == 1:
            w = w.reshape(1, -1)
        if w.ndim != 2 or w.shape[1] != 7 or len(w) == 0 or not np.all(np.isfinite(w)):
            raise CommandError(f"waypoints must be a finite (n>=1, 7) array, got {w.shape}")
        w.setflags(write=False)
        object.__setattr__(self, "waypoints", w)
        for name in ("max_velocity", "max_acceleration"):
            v = float(getattr(self, name))
            if not math.isfinite(v) or v <= 0.0:
                raise CommandError(f"{name} must be positive and finite, got {v!r}")
            object.__setattr__(self, name, v)


@dataclass(frozen=True, eq=False)
class JointSetpoint:
    """Command: a streamed reference, one per control tick (as a real Panda takes at 1 kHz).

    The arm's position motors track ``q`` [rad], with feed-forward velocity ``qd``
    [rad/s] over the next control tick; then the reference holds at ``q`` (at rest)
    until the next command. A closed-loop controller sends one each tick; unlike a
    :class:`JointPath`, nothing starts from rest.

    Attributes:
        q: arm configuration (7,) [rad].
        qd: joint velocities (7,) [rad/s] (default zero).
        max_velocity: per-joint speed limit [rad/s]: ``qd`` and the step from the
            reference now to ``q`` (per control tick) must keep under it.
    """

    q: NDArray[np.float64] = field(repr=False)
    qd: NDArray[np.float64] = field(default_factory=lambda: np.zeros(7), repr=False)
    max_velocity: float = DEFAULT_MAX_VELOCITY

    def __post_init__(self) -> None:
        for name in ("q", "qd"):
            v = getattr(self, name)
            a = np.array(v, dtype=np.float64, copy=True)
            if a.shape != (7,) or not np.all(np.isfinite(a)):
                raise CommandError(f"setpoint {name} must be 7 finite numbers, got {a.shape}")
            a.setflags(write=False)
            object.__setattr__(self, name, a)
        v = float(self.max_velocity)
        if not math.isfinite(v) or v <= 0.0:
            raise CommandError(f"max_velocity must be positive and finite, got {v!r}")
        object.__setattr__(self, "max_velocity", v)
        fast = np.flatnonzero(np.abs(self.qd) > v * (1.0 + 1e-9))
        if len(fast):
            j = int(fast[0])
            raise CommandError(f"setpoint joint {j + 1} velocity {self.qd[j]:.4g} rad/s "
                               f"exceeds max_velocity {v:.4g}")


@dataclass(frozen=True)
class _Segment:
    start: NDArray[np.float64]
    delta: NDArray[np.float64]
    t0: float
    t_acc: float
    t_total: float
    s_dot_max: float  # peak of ds/dt, s in [0, 1]
    start_list: tuple[float, ...] = ()  # start and delta as floats, for the per-step path
    delta_list: tuple[float, ...] = ()


def _segment(start: NDArray, end: NDArray, t0: float, v_max: float, a_max: float) -> _Segment:
    delta = end - start
    lists = (tuple(start.tolist()), tuple(delta.tolist()))
    d = float(np.max(np.abs(delta)))  # the slowest joint decides the timing
    if d == 0.0:
        return _Segment(start, delta, t0, 0.0, 0.0, 0.0, *lists)
    v, a = v_max / d, a_max / d  # limits in s-units
    if v * v / a >= 1.0:  # triangular: never reaches v
        t_acc = math.sqrt(1.0 / a)
        return _Segment(start, delta, t0, t_acc, 2.0 * t_acc, a * t_acc, *lists)
    t_acc = v / a
    return _Segment(start, delta, t0, t_acc, 1.0 / v + t_acc, v, *lists)


class PathFollower:
    """Turns a :class:`JointPath` into a reference ``(q, qdot)`` at any time."""

    def __init__(self, q_start: ArrayLike) -> None:
        self._hold = np.array(q_start, dtype=np.float64)
        self._hold_qd = [0.0] * len(self._hold)  # a streamed setpoint's velocity
        self._stream_until = -math.inf  # ... until this time [s]
        self._segments: list[_Segment] = []
        self._blend_profile: _Segment | None = None  # a blend path's profile ...
        self._blend_path: tuple[NDArray, NDArray] = (np.zeros((1, 7)), np.zeros(1))  # and path
        self._end_time = 0.0
        self._current = 0  # index of the segment found last (time mostly moves forward)

    def set_path(self, path: JointPath, t: float, lower: NDArray, upper: NDArray) -> None:
        """Start following ``path`` at time ``t`` [s] from the current reference."""
        w = path.waypoints
        bad = np.argwhere((w < lower - 1e-9) | (w > upper + 1e-9))
        if len(bad):
            i, j = bad[0]
            raise CommandError(
                f"waypoint {i} joint {j + 1} = {w[i, j]:.4g} rad is outside "
                f"[{lower[j]:.4g}, {upper[j]:.4g}]"
            )
        q0, _ = self.reference(t)
        self._segments = []
        self._blend_profile = None
        start, t0 = q0, t
        if path.blend:
            self._blend(np.vstack([q0[None, :], w]), t, path)
            return
        for end in w:
            seg = _segment(start, end, t0, path.max_velocity, path.max_acceleration)
            self._segments.append(seg)
            start, t0 = end.copy(), t0 + seg.t_total
        self._hold = start
        self._stream_until = -math.inf
        self._end_time = t0
        self._current = 0

    def _blend(self, w: NDArray, t: float, path: JointPath) -> None:
        """One profile along the polyline ``w`` (its first row is the reference now)."""
        step = np.max(np.abs(np.diff(w, axis=0)), axis=1)
        keep = np.concatenate([[True], step > 0.0])
        w, step = w[keep], step[step > 0.0]
        self._blend_path = (w, np.concatenate([[0.0], np.cumsum(step)]))
        total = float(self._blend_path[1][-1])
        # the profile of a one-joint move of the path's length: s is that joint's angle
        prof = _segment(np.zeros(1), np.array([max(total, 0.0)]), t, path.max_velocity,
                        path.max_acceleration)
        self._blend_profile = prof
        self._hold = w[-1].copy()
        self._stream_until = -math.inf
        self._end_time = t + prof.t_total
        self._current = 0

    def set_setpoint(self, sp: JointSetpoint, t: float, dt: float, lower: NDArray,
                     upper: NDArray) -> None:
        """Hold the streamed reference ``sp`` from time ``t`` [s] (control tick ``dt`` [s]).

        Raises:
            CommandError: ``q`` outside the joint limits, or farther from the reference
                now than ``max_velocity`` allows in one tick (a jump the arm would take
                as a blow).
        """
        q = sp.q
        bad = np.flatnonzero((q < lower - 1e-9) | (q > upper + 1e-9))
        if len(bad):
            j = int(bad[0])
            raise CommandError(f"setpoint joint {j + 1} = {q[j]:.4g} rad is outside "
                               f"[{lower[j]:.4g}, {upper[j]:.4g}]")
        now, _ = self.reference(t)
        step = np.abs(q - now)
        j = int(np.argmax(step))
        if step[j] > sp.max_velocity * dt * (1.0 + 1e-6) + 1e-12:
            raise CommandError(f"setpoint joint {j + 1} jumps {step[j]:.4g} rad in one "
                               f"{dt:.4g} s tick (max_velocity {sp.max_velocity:.4g} rad/s)")
        self._segments = []
        self._blend_profile = None
        self._hold = q.copy()
        self._hold_qd = sp.qd.tolist()
        self._stream_until = t + dt * (1.0 + 1e-6)
        self._end_time = t
        self._current = 0

    def done(self, t: float) -> bool:
        """Tell whether the reference has reached the last waypoint at ``t`` [s]."""
        return t >= self._end_time

    def reference(self, t: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Return the reference position [rad] and velocity [rad/s] at time ``t`` [s]."""
        q, qd = self.reference_lists(t)
        return np.array(q), np.array(qd)

    def reference_lists(self, t: float) -> tuple[list[float], list[float]]:
        """:meth:`reference` as lists of floats (the same numbers; cheaper every step)."""
        prof = self._blend_profile
        if prof is not None and t < prof.t0 + prof.t_total:
            return self._blend_reference(prof, t)
        segments = self._segments
        start = self._current
        # Each segment starts exactly where the one before ends (same float sum), so
        # no segment before the last one found can hold t >= its start: resume there.
        if start >= len(segments) or t < segments[start].t0:
            start = 0
        for k in range(start, len(segments)):
            seg = segments[k]
            if t < seg.t0 + seg.t_total:
                self._current = k
                s, sd = _profile(seg, t - seg.t0)
                return ([q + s * dq for q, dq in zip(seg.start_list, seg.delta_list, strict=True)],
                        [sd * dq for dq in seg.delta_list])
        if t <= self._stream_until:
            return self._hold.tolist(), list(self._hold_qd)
        return self._hold.tolist(), [0.0] * len(self._hold)

    def _blend_reference(self, prof: _Segment, t: float) -> tuple[list[float], list[float]]:
        w, cum = self._blend_path
        s, sd = _profile(prof, t - prof.t0)
        length = s * float(cum[-1])  # s runs 0..1 over the path's length
        # the piece that holds it: cum[k] <= length < cum[k + 1] (the last piece at the end)
        k = int(np.clip(np.searchsorted(cum, length, side="right") - 1, 0, len(cum) - 2))
        piece = float(cum[k + 1] - cum[k])
        f = min(max((length - float(cum[k])) / piece, 0.0), 1.0)
        dq = w[k + 1] - w[k]
        q = w[k] + f * dq
        qd = (sd * float(cum[-1]) / piece) * dq
        return q.tolist(), qd.tolist()


def _profile(seg: _Segment, tau: float) -> tuple[float, float]:
    """Trapezoidal s(tau) in [0, 1] and ds/dtau."""
    tau = max(tau, 0.0)
    a = seg.s_dot_max / seg.t_acc if seg.t_acc > 0 else 0.0
    if tau < seg.t_acc:
        return 0.5 * a * tau * tau, a * tau
    t_dec = seg.t_total - seg.t_acc
    if tau < t_dec:
        return 0.5 * a * seg.t_acc**2 + seg.s_dot_max * (tau - seg.t_acc), seg.s_dot_max
    r = seg.t_total - tau
    return 1.0 - 0.5 * a * r * r, a * r
