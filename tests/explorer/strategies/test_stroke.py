"""A closed-loop pad stroke on the box top: the deflection held, the contact kept, slow force."""

from __future__ import annotations

import math

import numpy as np
import pytest

from explorer.exceptions import InvalidInputError
from explorer.runtime.config import EpisodeConfig
from explorer.runtime.episode import EpisodeRuntime
from explorer.strategies.stroke import StrokeController, StrokeOptions
from robots.finger import deflection_angle
from robots.kinematics import READY_Q
from robots.poses import rotation_about
from sim.control import JointPath
from tests.explorer.helpers import PRESS_BOX, PRESS_TARGET, press_onto


def stroke_on_the_box_top(speed: float, length: float = 0.04) -> dict:
    """Touch the top at x = 0.48 with the finger tilted 0.35 rad (tip trailing), then stroke +x.

    Per tick: time, deflection, contact flag, the finger base's x.
    """
    cfg = EpisodeConfig(object=PRESS_BOX, target=PRESS_TARGET)
    with EpisodeRuntime(cfg) as rt:
        kin, spec = rt.kinematics, rt.world.spec
        R = np.diag([1.0, -1.0, -1.0]) @ rotation_about([0.0, 1.0, 0.0], -0.35)
        *_, tick = press_onto(rt, R, (0.48, 0.0), 0.090, 0.070, 0.03)
        # the arm lags its reference at a touch: bring the reference back to the arm
        tick = rt.tick(JointPath(np.array([np.array(tick.obs.q_arm)]), max_velocity=0.05))
        while not tick.path_done:
            tick = rt.tick()
        stroke = StrokeController(kin, rt.options.time_step, rt.world.arm_lower,
                                  rt.world.arm_upper, StrokeOptions(speed=speed))
        stroke.start(rt.world.commanded(), [1.0, 0.0, 0.0], [0.0, 0.0, 1.0], length)
        t0, sets0, rows = tick.obs.t, len(rt.sweeper.sets), []
        while (cmd := stroke.step(tick.obs.finger_angles)) is not None:
            tick = rt.tick(cmd)
            base = kin.link_poses(tick.obs.q_arm)[spec.PROXIMAL][:3, 3]
            rows.append((tick.obs.t - t0, deflection_angle(tick.obs.finger_angles),
                         float(tick.in_contact), base[0]))
            assert tick.obs.t - t0 < 10.0
        return {"rows": np.array(rows), "sets": len(rt.sweeper.sets) - sets0,
                "penetration": rt.world.max_sensing_penetration,
                "rigid": rt.world.rigid_collision_count, "travelled": stroke.travelled}


@pytest.mark.parametrize("speed", [0.015, 0.03])
def test_a_stroke_holds_the_deflection_and_the_contact_at_speed(speed) -> None:
    """The deflection stays near ``hold`` once settled (0.8 s), the contact never drops.

    Measured: 19.9 +- 0.2 deg at 15 mm/s and 19.6 +- 0.3 deg at 30 mm/s, contact on every
    settled tick, 0.02 mm into the box.
    """
    r = stroke_on_the_box_top(speed)
    a = r["rows"]
    settled = a[a[:, 0] > 0.8]
    assert len(settled) > 100
    hold = StrokeOptions().hold
    assert abs(settled[:, 1].mean() - hold) < np.deg2rad(1.0)
    assert settled[:, 1].min() > np.deg2rad(17.0) and settled[:, 1].max() < np.deg2rad(25.0)
    assert settled[:, 2].all()  # the contact flag never dropped
    base_speed = np.polyfit(settled[:, 0], settled[:, 3], 1)[0]
    assert base_speed == pytest.approx(speed, rel=0.05)
    assert r["travelled"] == pytest.approx(0.04, abs=0.001)
    assert r["penetration"] <= 0.0002 and r["rigid"] == 0
    assert r["sets"] >= 5  # the sweeper reopens sets as the contact moves


def test_bad_strokes_are_refused() -> None:
    from robots.kinematics import FingerArmKinematics

    kin = FingerArmKinematics()
    c = StrokeController(kin, 1 / 240, kin.lower, kin.upper)
    q = np.array(READY_Q)
    assert c.step(np.zeros(2)) is None  # nothing started
    for d, n, length, says in [([1, 0, 0], [0, 0, 0], 0.01, "normal"),
                               ([0, 0, 2], [0, 0, 1], 0.01, "direction"),
                               ([1, 0, 0], [0, 0, 1], 0.0, "length")]:
        with pytest.raises(InvalidInputError, match=says):
            c.start(q, d, n, length)
    with pytest.raises(InvalidInputError, match="hold"):
        StrokeOptions(hold=0.6)
    with pytest.raises(InvalidInputError, match="speed"):
        StrokeOptions(speed=-0.01)


def _base_velocity(kin, c: StrokeController, angles) -> np.ndarray:
    """The finger base's commanded velocity [m/s] of one step at deflection ``angles``."""
    from robots.finger import FingerSpec

    q0 = c.q_ref.copy()
    sp = c.step(np.asarray(angles, dtype=float))
    assert sp is not None
    return kin.frame_jacobian(FingerSpec.PROXIMAL, q0)[:3, :7] @ sp.qd


def test_a_stroke_brakes_before_the_joint_stop_and_turns_with_the_surface() -> None:
    from robots.kinematics import FingerArmKinematics

    kin = FingerArmKinematics()
    o = StrokeOptions(follow=100.0)
    t, n = np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.0, 1.0])

    def started() -> StrokeController:
        c = StrokeController(kin, 1 / 240, kin.lower, kin.upper, o)
        c.start(np.array(READY_Q), t, n, 0.05)
        return c

    at_hold = _base_velocity(kin, started(), [o.hold, 0.0])
    assert at_hold @ t == pytest.approx(o.speed, rel=0.05)
    braking = _base_velocity(kin, started(), [0.5 * (o.brake + o.halt), 0.0])
    assert braking @ t == pytest.approx(0.5 * o.speed, rel=0.1)
    halted = _base_velocity(kin, started(), [o.halt + 0.01, 0.0])
    assert abs(halted @ t) < 1e-3 * o.speed and halted @ n > 0.0  # lifts, does not go on
    # under the hold the servo presses towards the surface: the tangent turns down
    c = started()
    c.step(np.array([o.lost + 0.02, 0.0]))
    assert c.tangent[2] < 0.0 and c.turned > 0.0
    np.testing.assert_allclose(c.tangent @ c.normal, 0.0, atol=1e-12)
    # over the hold it lifts, and the tangent stays (a rising surface is the brake's)
    c = started()
    c.step(np.array([o.brake, 0.0]))
    assert c.turned == 0.0 and np.allclose(c.tangent, t)
    with pytest.raises(InvalidInputError, match="brake"):
        StrokeOptions(brake=math.radians(30.0))
