"""A subset of the issue's must-show: generated test objects, every guarded strategy, sound.

The full table (20 generated test objects and the five shipped shapes, 3 seeds, 120 s,
with and without paper noise) is ``explorer compare --objects gen:test box cylinder
sphere l_block u_channel --strategies random_probes scripted planned grasp --budget 120``;
this runs a few of its episodes, shorter, so that CI sees a regression.
"""

from __future__ import annotations

import pytest

from explorer.evaluation.episodes import run_episode
from explorer.runtime.config import EpisodeConfig, parse_object
from explorer.runtime.episode import PENETRATION_BOUND

CASES = [
    ("gen:polyhedron:100", "random_probes", "none"),
    ("gen:extrusion:101", "scripted", "none"),
    ("gen:overhang:102", "planned", "none"),
    ("gen:union:103", "grasp", "none"),
    ("gen:superquadric:100", "random_probes", "paper"),
]


@pytest.mark.slow
@pytest.mark.parametrize(("obj", "strategy", "noise"), CASES)
def test_guarded_strategies_keep_generated_test_objects_sound(obj: str, strategy: str,
                                                              noise: str) -> None:
    cfg = EpisodeConfig(object=parse_object(obj), strategy=strategy, budget=60.0, noise=noise)
    m = run_episode(cfg).metrics
    assert m["rigid_collisions"] == 0
    assert m["soundness_violations"] == 0
    assert m["soundness_violations_centre"] == 0
    # the distal link stays within the sweeper's penetration allowance of the true solid
    assert m["finger_penetration_max_mm"] <= 1000.0 * PENETRATION_BOUND
    assert m["free_coverage"] > 0.0  # it swept something
