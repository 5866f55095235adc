"""Strokes in the probe executor: which way a stroke goes, and a stroking episode."""

from __future__ import annotations

import numpy as np
import pytest

from explorer.evaluation.episodes import run_episode
from explorer.exceptions import InvalidInputError
from explorer.runtime.config import EpisodeConfig
from explorer.strategies.planned import PlannedOptions
from explorer.strategies.stroking import stroke_direction
from robots.poses import make_pose, rotation_about


def test_a_stroke_drags_the_tip_it_never_pushes_it() -> None:
    up = np.array([0.0, 0.0, 1.0])
    # the finger's axis (z) leans to +x from straight down: the base moves to -x
    R = np.diag([1.0, -1.0, -1.0]) @ rotation_about([0.0, 1.0, 0.0], 0.35)
    assert R[0, 2] > 0.0
    t = stroke_direction(make_pose(R, [0.5, 0.0, 0.1]), up)
    np.testing.assert_allclose(t, [-1.0, 0.0, 0.0], atol=1e-12)
    # on a side face (outward normal -y) a finger pointing down and into the face
    # (+y) strokes upwards
    a = np.array([0.0, np.sin(0.5), -np.cos(0.5)])
    x = np.array([1.0, 0.0, 0.0])
    T = make_pose(np.column_stack([x, np.cross(a, x), a]), [0.5, 0.0, 0.05])
    np.testing.assert_allclose(stroke_direction(T, np.array([0.0, -1.0, 0.0])), up, atol=1e-12)
    # square to the face: no direction
    assert stroke_direction(make_pose(np.diag([1.0, -1.0, -1.0]), [0, 0, 0]), up) is None


def test_stroke_options_are_checked() -> None:
    for bad, says in [({"stroke": -0.1}, "stroke"), ({"side_strokes": "sideways"},
                                                     "side_strokes"),
                      ({"lane_spacing": 0.0}, "lane_spacing"), ({"raster": -1}, "raster")]:
        with pytest.raises(InvalidInputError, match=says):
            PlannedOptions(**bad)


@pytest.mark.slow
def test_planned_strokes_the_box_soundly_and_covers_more_than_it_pokes() -> None:
    """30 s on the box, strokes on vs off: measured 0.071 vs 0.023 ``coverage_5mm``.

    Measured under the paper's span rule (``contact_radius=None``): under the radius rule
    neither localizes a set in 30 s (their sets are patches, closed as bounding surfaces),
    and the comparison is of where the finger met the surface, which both rules see alike.
    """
    out = {}
    for stroke in (0.0, 0.12):
        cfg = EpisodeConfig(strategy="planned", budget=30.0, seed=0, contact_radius=None,
                            strategy_options={"stroke": stroke, "blend": True})
        r = run_episode(cfg)
        m = r.metrics
        assert m["soundness_violations"] == 0 and m["rigid_collisions"] == 0
        out[stroke] = (m["coverage_5mm"], r.strategy)
    cov_poke, cov_stroke = out[0.0][0], out[0.12][0]
    strokes = out[0.12][1]["strokes"]
    assert strokes["strokes"] >= 3 and strokes["mean_speed_m_s"] >= 0.02
    assert "strokes" not in out[0.0][1]
    assert cov_stroke >= 2.0 * cov_poke and cov_stroke >= 0.05, (cov_poke, cov_stroke)
