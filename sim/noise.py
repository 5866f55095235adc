"""Sensor noise: bounded, so the sweeper's safety margin can provably cover it."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from robots.kinematics import FingerArmKinematics
from sim.exceptions import OptionsError


@dataclass(frozen=True)
class NoiseModel:
    """What the sensors add to the truth.

    Every reading is the true value plus independent noise drawn uniformly
    from ``[-bound, +bound]``, so errors are bounded by construction.

    Attributes:
        arm_joint_bound: arm encoder error bound [rad].
        finger_angle_bound: error bound of each finger deflection angle [rad].
        sample_rate: sensor rate [Hz]; None samples at every simulation step.
            Between samples the last reading is held.
        dropout_probability: chance that a due sample is lost (the previous
            reading is held, with its old time stamp).

    """

    arm_joint_bound: float = 0.0
    finger_angle_bound: float = 0.0
    sample_rate: float | None = None
    dropout_probability: float = 0.0

    def __post_init__(self) -> None:
        for name in ("arm_joint_bound", "finger_angle_bound"):
            v = getattr(self, name)
            if not math.isfinite(v) or v < 0.0:
                raise OptionsError(f"NoiseModel.{name} must be finite and >= 0 [rad], got {v!r}")
        if self.sample_rate is not None and not (self.sample_rate > 0.0):
            raise OptionsError(
                f"NoiseModel.sample_rate must be positive [Hz], got {self.sample_rate}"
            )
        if not 0.0 <= self.dropout_probability < 1.0:
            raise OptionsError(
                f"NoiseModel.dropout_probability must be in [0, 1), got {self.dropout_probability}"
            )

    @classmethod
    def none(cls) -> NoiseModel:
        """Perfect sensors, sampled every step."""
        return cls()

    @classmethod
    def paper(cls) -> NoiseModel:
        """Emulate the paper's miniBIRD trackers: 0.5 deg deflection, about 0.5 mm position.

        The deflection error bound is 0.5 deg per axis. The 0.5 mm position
        resolution becomes an arm encoder bound of 1e-4 rad, which moves the
        finger links by at most 0.45 mm anywhere in the workspace
        (:func:`worst_case_link_error`). The trackers' 15 Hz rate is not
        imposed here; the preset ``"paper15"`` adds it.
        """
        return cls(arm_joint_bound=1e-4, finger_angle_bound=math.radians(0.5))

    @classmethod
    def from_name(cls, name: str) -> NoiseModel:
        """Preset by name: ``"none"``, ``"paper"`` or ``"paper15"`` (paper, sampled at 15 Hz)."""
        if name not in _PRESETS:
            raise OptionsError(f"unknown noise preset {name!r}; known: {', '.join(_PRESETS)}")
        return _PRESETS[name]()


_PRESETS: dict[str, Callable[[], NoiseModel]] = {
    "none": NoiseModel.none,
    "paper": NoiseModel.paper,
    "paper15": lambda: replace(NoiseModel.paper(), sample_rate=15.0),
}
#: Names :meth:`NoiseModel.from_name` knows.
NOISE_PRESETS: tuple[str, ...] = tuple(_PRESETS)


def worst_case_link_error(noise: NoiseModel, kinematics: FingerArmKinematics,
                          max_link_speed: float = 0.0) -> dict[str, float]:
    """Bound [m] on the world-position error of any point of each finger link.

    Computing link poses from noisy readings puts every point of a link within
    this distance of its true position, in every configuration (see
    :meth:`FingerArmKinematics.position_error_bound`). When readings are held
    between samples, a link moving at up to ``max_link_speed`` [m/s] also
    travels ``max_link_speed / sample_rate`` before the next sample (dropouts
    make it longer; that term is not bounded here).
    """
    bounds = kinematics.position_error_bound(noise.arm_joint_bound, noise.finger_angle_bound)
    if noise.sample_rate is not None:
        bounds = {k: v + max_link_speed / noise.sample_rate for k, v in bounds.items()}
    return bounds


class UniformStream:
    """Draws from a generator in blocks, yielding exactly the numbers single draws would.

    ``Generator.random()`` and ``Generator.uniform(-1, 1, n)`` both consume
    one double ``u`` in [0, 1) per value (``uniform`` returns ``-1 + 2 u``),
    and a block ``random(n)`` yields the same doubles as ``n`` single calls.
    So reading a block in order reproduces the unbuffered stream bit for bit,
    while a call costs a list slice instead of a trip through the generator
    (the sensors draw nine values every simulation step).

    Args:
        rng: the generator to draw from (it runs ahead by up to ``block`` values).
        block: values drawn per refill.

    """

    def __init__(self, rng: np.random.Generator, block: int = 4096) -> None:
        self._rng = rng
        self._block = block
        self._u: list[float] = []
        self._s: list[float] = []
        self._pos = 0

    def _refill(self, n: int) -> None:
        u = np.concatenate([self._u[self._pos:], self._rng.random(max(n, self._block))])
        self._u = u.tolist()
        self._s = (2.0 * u - 1.0).tolist()  # -1 + 2 u bit for bit, as uniform(-1, 1) has it
        self._pos = 0

    def random(self) -> float:
        """Next value in [0, 1), as ``rng.random()``."""
        if self._pos >= len(self._u):
            self._refill(1)
        self._pos += 1
        return self._u[self._pos - 1]

    def symmetric(self, n: int) -> list[float]:
        """Next ``n`` values in [-1, 1), as ``rng.uniform(-1.0, 1.0, n).tolist()``."""
        if self._pos + n > len(self._u):
            self._refill(n)
        pos = self._pos
        self._pos = pos + n
        return self._s[pos:pos + n]
