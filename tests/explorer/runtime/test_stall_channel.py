"""The detector's second channel: an arm blocked along the finger is a contact.

A finger pointing straight down, pushed onto the box's top, bends its joint little: the
force runs along the finger. The arm then lags its commanded path, and the runtime reads
that as contact (``EpisodeConfig.stall_lag``) before the joint alone would.
"""

from __future__ import annotations

import numpy as np
import pytest

from explorer.runtime.config import EpisodeConfig
from explorer.runtime.episode import EpisodeRuntime
from sim.control import JointPath
from tests.explorer.helpers import PRESS_BOX, PRESS_TARGET, press_onto


def _push(stall_lag: float | None) -> dict:
    """Go 8 mm above the top, tip down, then press 10 mm into it at 0.05 rad/s."""
    cfg = EpisodeConfig(object=PRESS_BOX, target=PRESS_TARGET, stall_lag=stall_lag)
    with EpisodeRuntime(cfg) as rt:
        down = np.diag([1.0, -1.0, -1.0])  # the distal link's +z (to the tip) along world -z
        q_above, t0, tick = press_onto(rt, down, (0.5, 0.0), 0.088, 0.070, 0.05)
        out = {"t": tick.obs.t - t0, "stalled": tick.stalled, "bent": rt.detector.in_contact,
               "deflection": rt.detector.magnitude, "sets": rt.sweeper.sets,
               "grid": rt.map.grid, "penetration": rt.world.max_sensing_penetration}
        # backing off frees the arm: the lag falls under its release, the contact ends
        tick = rt.tick(JointPath(np.array([q_above]), max_velocity=0.05))
        for _ in range(480):
            tick = rt.tick()
        out["after"] = (tick.in_contact, tick.stalled)
        return out


@pytest.fixture(scope="module")
def pushes() -> tuple[dict, dict]:
    return _push(0.003), _push(None)


def test_a_push_along_the_finger_is_sensed_by_the_stall_before_the_joint(pushes) -> None:
    both, joint_only = pushes
    assert both["stalled"] and not both["bent"]  # the arm's channel, the joint under 15 deg
    assert both["deflection"] < np.deg2rad(15.0)
    assert not joint_only["stalled"] and joint_only["bent"]
    assert both["t"] < joint_only["t"] - 0.1  # measured: 0.48 s against 0.79 s
    assert both["penetration"] <= 0.0002
    assert both["after"] == (False, False)


def test_a_stall_opens_a_contact_set_that_holds_the_touched_surface(pushes) -> None:
    both, _ = pushes
    (s,) = both["sets"]
    g = both["grid"]
    c = g.centers(g.unlinear(s.voxels))
    under_tip = (np.abs(c[:, 0] - 0.5) < 0.004) & (np.abs(c[:, 1]) < 0.004)
    on_top = np.abs(c[:, 2] - 0.0805) < 0.0006  # the voxel layer just above the top face
    assert np.any(under_tip & on_top)
