"""The episode's object skin reaches the simulator and episode.json."""

import pytest

from explorer.exceptions import InvalidInputError
from explorer.runtime.config import EpisodeConfig
from explorer.runtime.episode import EpisodeRuntime
from sim.world_options import OBJECT_SKIN


@pytest.mark.parametrize("skin", [None, 0.0, 0.0005])
def test_the_episode_builds_its_object_with_the_configured_skin(skin):
    cfg = EpisodeConfig() if skin is None else EpisodeConfig(object_skin=skin)
    with EpisodeRuntime(cfg) as rt:
        assert rt.world.objects[0].margin == (OBJECT_SKIN if skin is None else skin)
    assert cfg.to_json()["object_skin"] == cfg.object_skin


@pytest.mark.parametrize("bad", [-1e-4, float("inf"), 0.01, "thick"])
def test_a_bad_skin_is_refused(bad):
    with pytest.raises(InvalidInputError, match="object_skin"):
        EpisodeConfig(object_skin=bad)
