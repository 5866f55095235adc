"""Contact detection from the compliant joint's deflection (paper section II).

The finger is moved slowly with its joint unactuated, so deflection beyond a
threshold is attributed to contact. One artifact is corrected: when the finger
snaps back after a long deflection, the angle is still past the threshold while
the finger swings through free space. A snap-back is a free spring-damper
motion, much faster than anything the slowly moving hand imposes, so it is
recognised by the joint's angular acceleration.

:class:`ContactDetector` fits a quadratic by least squares to the deflection
magnitude over a short window of samples (robust to sampling jitter and noise)
to estimate its rate and acceleration, and applies:

- onset when the magnitude reaches ``threshold`` (and no snap-back is under way);
- release when it falls below ``release`` (hysteresis against noise);
- snap-back when, in contact, the magnitude falls while its acceleration
  exceeds ``snapback_acceleration`` (or it falls faster than ``snapback_rate``):
  contact ends at once, and the detector stays off until the magnitude has
  fallen below ``release``, or until it holds still at or above ``threshold``
  (rate under ``steady_rate``, acceleration under ``snapback_acceleration``): a
  finger held bent is in contact, whatever shook it (a stroke's stick-slip looks
  like the start of a snap-back, and the stroke goes on pressing).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from explorer.exceptions import InvalidInputError


def deflection_magnitude(finger_angles: ArrayLike) -> float:
    """Rotation angle [rad] of the distal link relative to the proximal one.

    For two orthogonal revolute axes in series, ``R = Rx(a) Ry(b)`` and
    ``cos(angle) = (trace(R) - 1) / 2`` with ``trace = cos a + cos b + cos a cos b``
    (the same for either order of the axes): the paper's "angle between the
    distal and proximal trackers".
    """
    a = np.asarray(finger_angles, dtype=np.float64).reshape(-1)
    if a.shape != (2,):
        raise InvalidInputError(f"finger_angles must hold 2 angles [rad], got shape {a.shape}")
    ca, cb = np.cos(a[0]), np.cos(a[1])
    c = 0.5 * (ca + cb + ca * cb - 1.0)
    return float(np.arccos(min(1.0, max(-1.0, c))))


@dataclass(frozen=True)
class DetectorOptions:
    """Options of :class:`ContactDetector`.

    Attributes:
        threshold: deflection magnitude [rad] at which contact begins (paper: 15 deg).
        release: magnitude [rad] below which contact ends (hysteresis; <= threshold).
        snapback_acceleration: magnitude of the deflection's acceleration [rad/s^2]
            above which a falling deflection is read as a snap-back, not contact.
            The default sits between the ~1700 rad/s^2 of a recorded snap-back and
            the ~400 rad/s^2 that 0.5 deg noise gives in steady contact at 240 Hz
            (``tests/data/snapback_trace.csv``).
        snapback_rate: a deflection falling faster than this [rad/s] is a snap-back
            too (the hand moves far slower; a free finger falls at ~20 rad/s).
        window: samples in the least-squares fit of rate and acceleration (>= 3).
        steady_rate: after a snap-back, a magnitude at or above ``threshold`` changing
            slower than this [rad/s] (and not accelerating as a snap-back does) is a
            held contact again.
    """

    threshold: float = float(np.deg2rad(15.0))
    release: float = float(np.deg2rad(12.0))
    snapback_acceleration: float = 600.0
    snapback_rate: float = 6.0
    window: int = 5
    steady_rate: float = 0.5

    def __post_init__(self) -> None:
        for name in ("threshold", "release", "snapback_acceleration", "snapback_rate",
                     "steady_rate"):
            v = getattr(self, name)
            if not np.isfinite(v) or v <= 0:
                raise InvalidInputError(f"DetectorOptions.{name} must be > 0, got {v!r}")
        if self.release > self.threshold:
            raise InvalidInputError(
                f"release ({self.release} rad) must not exceed threshold ({self.threshold} rad)"
            )
        if self.window < 3:
            raise InvalidInputError(f"window must be >= 3 samples, got {self.window}")


class ContactDetector:
    """Boolean contact from sampled, noisy finger angles.

    Args:
        options: thresholds; see :class:`DetectorOptions`.
    """

    def __init__(self, options: DetectorOptions | None = None) -> None:
        self.options = options or DetectorOptions()
        self.reset()

    def reset(self) -> None:
        """Forget the history (no contact)."""
        self._t: deque[float] = deque(maxlen=self.options.window)
        self._m: deque[float] = deque(maxlen=self.options.window)
        self.in_contact = False
        self.snapping_back = False
        self.magnitude = 0.0
        self.rate = 0.0
        self.acceleration = 0.0
        self.snapbacks = 0
        self._fits: dict[tuple[int, ...], tuple[tuple[float, ...], tuple[float, ...]]] = {}

    def update(self, finger_angles: ArrayLike, t: float) -> bool:
        """Feed one sample (angles [rad] at time ``t`` [s]); returns the contact flag.

        A sample whose time does not increase, or whose angles are not finite (a
        dropout), is ignored and the previous flag returned.
        """
        if type(finger_angles) is np.ndarray and finger_angles.shape == (2,):
            a, b = finger_angles.tolist()  # fast path: one call per control tick
        else:
            flat = np.asarray(finger_angles, dtype=np.float64).reshape(-1)
            if flat.shape != (2,):
                raise InvalidInputError(
                    f"finger_angles must hold 2 angles [rad], got shape {flat.shape}"
                )
            a, b = flat.tolist()
        if not (math.isfinite(a) and math.isfinite(b) and math.isfinite(t)):
            return self.in_contact
        if self._t and t <= self._t[-1]:
            return self.in_contact
        ca, cb = math.cos(a), math.cos(b)
        m = math.acos(min(1.0, max(-1.0, 0.5 * (ca + cb + ca * cb - 1.0))))
        self._t.append(float(t))
        self._m.append(m)
        self.magnitude = m
        self._estimate_derivatives()
        o = self.options
        if self.in_contact:
            if m < o.release:
                self.in_contact = False
            elif self.rate < 0.0 and (
                abs(self.acceleration) > o.snapback_acceleration or -self.rate > o.snapback_rate
            ):
                self.in_contact = False
                self.snapping_back = True
                self.snapbacks += 1
        elif self.snapping_back:
            if m < o.release:
                self.snapping_back = False
            elif (m >= o.threshold and abs(self.rate) < o.steady_rate
                  and abs(self.acceleration) < o.snapback_acceleration):
                self.snapping_back = False  # held bent: a contact after all
                self.in_contact = True
        elif m >= o.threshold:
            self.in_contact = True
        return self.in_contact

    def _estimate_derivatives(self) -> None:
        n = len(self._t)
        if n < 3:
            self.rate = 0.0
            self.acceleration = 0.0
            return
        last = self._t[-1]
        key = tuple(round((ti - last) * 1e9) for ti in self._t)  # sample offsets [ns]
        rows = self._fits.get(key)
        if rows is None:
            # rate and acceleration rows of the least-squares fit's pseudo-inverse
            # (samples come at a fixed rate, so a handful of keys cover a run)
            rows = fit_rows(np.asarray(self._t) - last)
            if len(self._fits) > 256:
                self._fits.clear()
            self._fits[key] = rows
        m = self._m
        r, a = rows
        self.rate = sum(ri * mi for ri, mi in zip(r, m, strict=True))
        self.acceleration = sum(ai * mi for ai, mi in zip(a, m, strict=True))


def fit_rows(t: NDArray[np.float64]) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """Weights giving rate and acceleration from samples at times ``t`` (0 = newest).

    Rows 1 and 2 of the pseudo-inverse of ``[1, t, t^2 / 2]``: the least-squares
    quadratic's derivatives at the newest sample are ``rows @ magnitudes``.
    """
    A = np.stack([np.ones(len(t)), t, 0.5 * t * t], axis=1)
    P = np.linalg.pinv(A)
    return tuple(P[1].tolist()), tuple(P[2].tolist())


class StallDetector:
    """Contact from the arm's tracking error: a second channel beside the joint's deflection.

    A force along the finger, or whose line passes near the compliant joint, bends the
    joint too little to be seen while the arm pushes on; the arm then lags its commanded
    path (measured: 0.09 mm median and 0.40 mm at most in free motion, 20 mm while blocked).
    Fed the fingertip's lag [m] (its position at the commanded arm angles less that at
    the measured ones, finger straight) each tick, it reports contact from when the lag
    reaches ``threshold`` until it falls below ``release``.

    Args:
        threshold: lag [m] that means the arm is blocked (default 3 mm).
        release: lag [m] below which it is free again (default half the threshold).

    Raises:
        InvalidInputError: a length not positive and finite, or ``release > threshold``.
    """

    def __init__(self, threshold: float = 0.003, release: float | None = None) -> None:
        for name, v in (("threshold", threshold), ("release", release)):
            if v is None and name == "release":
                continue
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                raise InvalidInputError(f"stall {name} must be a length > 0 [m], got {v!r}")
        rel = 0.5 * threshold if release is None else release
        if rel > threshold:
            raise InvalidInputError(
                f"stall release ({rel} m) must not exceed its threshold ({threshold} m)")
        self.threshold, self.release = float(threshold), float(rel)
        self.stalled = False
        self.lag = 0.0

    def update(self, lag: float) -> bool:
        """Feed the tip's lag [m] now; returns whether the arm is stalled.

        A lag that is not finite (a dropped reading) leaves the flag as it was.
        """
        if math.isfinite(lag):
            self.lag = float(lag)
            self.stalled = lag >= self.release if self.stalled else lag >= self.threshold
        return self.stalled
