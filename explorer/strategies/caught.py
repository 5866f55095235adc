"""A finger caught on the object during an unguarded move: follow it, or release it.

A back-off, retreat or transfer that bends the finger further while a contact is
detected (``ProbeOptions.strain``) has caught on the object; going on would press
the joint onto its stop. :func:`comply` follows the finger (up to
``comply_limit`` times a probe) and goes back to the probe's start;
:func:`release`, once that is used up, ends the probe with the joint unloaded.
Both act on :class:`~explorer.strategies.probes.ProbeExecutor` (through
:class:`CatchHost`), kept here to keep that module readable.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol

import numpy as np
from numpy.typing import NDArray

from explorer.strategies.motions import distal_pose
from explorer.strategies.sites import Segment, shifted
from robots.finger import FingerSpec
from sim.control import JointPath
from sim.observation import Observation

if TYPE_CHECKING:
    from explorer.runtime.strategy import StrategyContext
    from explorer.strategies.probe_options import ProbeOptions


class CatchHost(Protocol):
    """What following or releasing a caught finger needs of the probe executor."""

    options: ProbeOptions
    ctx: StrategyContext
    v_slow: float
    tip: NDArray[np.float64]
    probe_frame: tuple[NDArray, NDArray, NDArray] | None
    complies: int
    releases: int
    _complied: int

    def plan_lines(self, q0: NDArray, poses: list[NDArray], guarded: list[bool]
                   ) -> list[Segment] | None:
        """Straight lines from ``q0`` through ``poses``, or None."""

    def set_plan(self, plan: list[Segment]) -> None:
        """Run ``plan`` after the motion now running."""

    def send(self, seg: Segment) -> JointPath:
        """Start ``seg`` now."""


def comply(ex: CatchHost, q: NDArray, obs: Observation) -> JointPath | None:
    """Follow the finger caught on the object, then go back to the probe's start.

    The arm moves so that the undeflected distal link comes where the deflected
    one is (the joint unloads where the link already is) or, where the wrist
    cannot turn so, only shifts it by the tip's deflection (at the contact,
    farther from the object than the deflected link). None when neither
    plans with the rigid bodies kept clear, or the probe followed the finger
    ``comply_limit`` times already.
    """
    if ex._complied >= ex.options.comply_limit or ex.probe_frame is None:
        return None
    for T in unloaded_poses(ex, q, obs):
        plan = ex.plan_lines(q, [T, ex.probe_frame[0]], [False, False])
        if plan is not None:
            ex._complied += 1
            ex.complies += 1
            plan[0].kind, plan[1].kind = "comply", "retreat"
            ex.set_plan(plan[1:])
            return ex.send(plan[0])
    return None


def unloaded_poses(ex: CatchHost, q: NDArray, obs: Observation) -> tuple[NDArray, NDArray]:
    """Distal poses that unload a caught finger.

    Onto the deflected link, or (where the wrist cannot turn so) shifted by the
    tip's deflection.
    """
    kin = ex.ctx.kinematics
    T_def = kin.link_poses(q, obs.finger_angles)[FingerSpec.DISTAL]
    T_now = distal_pose(kin, q)
    return T_def, shifted(T_now, (T_def @ ex.tip - T_now @ ex.tip)[:3])


def release(ex: CatchHost, q: NDArray, obs: Observation) -> JointPath:
    """End a probe whose caught finger may not be followed again, instead of dragging it.

    Once ``comply_limit`` follows are used up (or none plans), a motion that goes
    on pressing the caught finger bends its joint onto the stop (measured: a
    retreat dragged it from 6 to 29 degrees in 2 s, a rigid collision). The arm
    unloads the joint where the link is, as a comply move does, and the probe ends
    there (its way back is dropped; the next probe starts from there); where no
    such move plans, the arm stops where it is.
    """
    ex.releases += 1
    seg = Segment(q[None, :], ex.v_slow, False)
    for T in unloaded_poses(ex, q, obs):
        plan = ex.plan_lines(q, [T], [False])
        if plan is not None:
            seg = plan[0]
            break
    seg.kind = "release"
    ex.set_plan([])
    return ex.send(seg)
