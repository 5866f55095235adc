"""The ``random_probes`` baseline: scripted's guarded probes at random sites."""

from __future__ import annotations

import numpy as np

from explorer.episode import EpisodeConfig, run_episode
from explorer.strategies import available, make_strategy
from explorer.strategies.random_probes import RandomProbesStrategy

BOX = {"kind": "box", "size": [0.06, 0.04, 0.08]}


def test_registered() -> None:
    assert "random_probes" in available()
    assert isinstance(make_strategy("random_probes"), RandomProbesStrategy)


def test_short_episode_is_safe_and_repeats_with_its_seed() -> None:
    cfg = EpisodeConfig(object=BOX, strategy="random_probes", budget=10.0, seed=3)
    a, b = run_episode(cfg), run_episode(cfg)
    for r in (a, b):
        assert r.metrics["rigid_collisions"] == 0
        assert r.metrics["soundness_violations"] == 0
    assert np.array_equal(a.map.dense(), b.map.dense())
    other = run_episode(EpisodeConfig(object=BOX, strategy="random_probes", budget=10.0, seed=4))
    assert not np.array_equal(a.map.dense(), other.map.dense())  # the seed chooses the sites
