"""The strategy plug-in interface: what moves the arm next.

A strategy sees what the robot knows — the observation (sensor readings), the
contact flag from the detector, the sweeper (map and contact sets) and a
:class:`StrategyContext` (kinematics, the target volume standing in for the
vision system, joint limits, a seeded generator) — and never ground truth.

Each control tick the episode calls :meth:`Strategy.next_command`; the answer is
a :class:`sim.control.JointPath` that replaces the path being followed, a
:class:`sim.control.JointSetpoint` (a streamed reference for this tick, for motion
in closed loop), ``None`` to keep following what was commanded, or :data:`DONE` to
end the episode early.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar, Final, Generic, TypeVar

import numpy as np
from numpy.typing import NDArray

from explorer.runtime.options import Options

if TYPE_CHECKING:
    from explorer.sweeping.sweeper import Sweeper, UpdateResult
    from robots.finger import FingerSpec
    from robots.kinematics import FingerArmKinematics
    from sim.control import JointPath, JointSetpoint
    from sim.observation import Observation

    #: What a strategy commands: a path to follow or this tick's streamed setpoint.
    Command = JointPath | JointSetpoint


class Done:
    """The type of :data:`DONE`, the command that ends an episode (one instance)."""

    def __repr__(self) -> str:
        return "DONE"


#: Returned by :meth:`Strategy.next_command` to end the episode.
DONE: Final = Done()


@dataclass(frozen=True, eq=False)
class StrategyContext:
    """What a strategy may know besides the sensors.

    Attributes:
        kinematics: Pinocchio model of arm and finger (FK, Jacobians, IK).
        finger: the finger's description (link shapes, limits, stiffness).
        target_lo, target_hi: corners [m] of the target volume (world), which
            stands in for the vision system of the paper: the object is inside.
        q_lower, q_upper: arm joint limits [rad].
        time_step: control period [s].
        max_joint_velocity: speed limit for commanded paths [rad/s].
        rng: the episode's seeded generator (the only source of randomness).
        table_z: height [m] of the table top.
    """

    kinematics: FingerArmKinematics
    finger: FingerSpec
    target_lo: NDArray[np.float64]
    target_hi: NDArray[np.float64]
    q_lower: NDArray[np.float64]
    q_upper: NDArray[np.float64]
    time_step: float
    max_joint_velocity: float
    rng: np.random.Generator
    table_z: float = 0.0


@dataclass(frozen=True)
class Tick:
    """One control tick as the strategy sees it.

    Attributes:
        obs: the sensor readings.
        in_contact: the detector's flag.
        update: what the sweeper did with this tick.
        path_done: the arm has reached the end of the commanded path.
        stalled: the arm lags its commanded path (the tracking-error channel, which
            ``in_contact`` includes): something the joint's deflection does not show
            holds the finger.
    """

    obs: Observation
    in_contact: bool
    update: UpdateResult
    path_done: bool
    stalled: bool = False


#: The options dataclass of a strategy.
OptionsT = TypeVar("OptionsT", bound=Options)


class Strategy(ABC, Generic[OptionsT]):
    """Base class of strategies; one concrete class per file, registered by ``name``.

    A strategy's options are its :attr:`options_class` dataclass (frozen, validated);
    ``Strategy(**values)`` or ``Strategy(options, **values)`` builds them, an
    unknown or bad option is an :class:`~explorer.exceptions.InvalidInputError`,
    and :meth:`describe` is the options as JSON. A subclass that takes no options
    keeps the empty :class:`~explorer.runtime.options.Options`. ``Strategy[MyOptions]``
    types :attr:`options` for a type checker.
    """

    name: ClassVar[str]
    #: the dataclass of this strategy's options
    options_class: ClassVar[type[Options]] = Options
    #: wall time [s] of each planning decision, for strategies that plan (reported
    #: as ``planning_time_p50_s``); a planning strategy sets its own list
    planning_times: Sequence[float] = ()

    def __init__(self, options: Options | None = None, /, **values: Any) -> None:
        self.options: OptionsT = self.options_class.of(options, **values)  # type: ignore[assignment]

    @abstractmethod
    def reset(self, ctx: StrategyContext, obs: Observation) -> None:
        """Start an episode from the first observation."""

    @abstractmethod
    def next_command(self, tick: Tick, sweeper: Sweeper) -> Command | Done | None:
        """The command now: a path or a setpoint, ``None`` (carry on) or :data:`DONE`."""

    def describe(self) -> dict[str, object]:
        """JSON-ready description for ``episode.json``: the name and the options."""
        return {"name": self.name, **self.options.to_json()}
