"""The Gymnasium environment: the checker, determinism, the spaces."""

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")

from gymnasium.utils.env_checker import check_env  # noqa: E402

from explorer.runtime.config import EpisodeConfig  # noqa: E402
from explorer.runtime.gym_env import OBS_SIZE, SpaceSweepingEnv, register  # noqa: E402


def _env():
    # 24 ticks a step: the arm moves far enough in a step to sweep new voxels at the
    # start, 8 mm inside the target volume's top
    return SpaceSweepingEnv(EpisodeConfig(budget=1.0, strategy="random"), ticks_per_step=24)


def test_passes_the_gymnasium_checker():
    env = _env()
    try:
        check_env(env, skip_render_check=True)
    finally:
        env.close()


def _rollout(seed):
    env = _env()
    try:
        obs, _ = env.reset(seed=seed)
        rng = np.random.default_rng(seed)
        out = [obs]
        rewards = []
        truncated = False
        while not truncated:
            obs, r, terminated, truncated, info = env.step(
                rng.uniform(-1, 1, 6).astype(np.float32)
            )
            out.append(obs)
            rewards.append(r)
            assert obs.shape == (OBS_SIZE,) and obs.dtype == np.float32
            assert env.observation_space.contains(obs)
            assert not terminated
            assert info["rigid_collisions"] == 0
        return np.array(out), np.array(rewards), info
    finally:
        env.close()


def test_two_rollouts_with_one_seed_are_identical():
    a_obs, a_rew, a_info = _rollout(5)
    b_obs, b_rew, b_info = _rollout(5)
    assert np.array_equal(a_obs, b_obs) and np.array_equal(a_rew, b_rew)
    assert a_info == b_info
    assert a_info["sim_time_s"] == pytest.approx(1.0, abs=0.06)
    assert a_rew.sum() > 0  # sweeping free space is rewarded
    c_obs, _, _ = _rollout(6)
    assert not np.array_equal(a_obs, c_obs)


def test_registered_id_makes_the_env():
    register()
    env = gym.make("SpaceSweeping-v0", config=EpisodeConfig(budget=0.5), ticks_per_step=12)
    try:
        obs, _ = env.reset(seed=0)
        assert env.observation_space.contains(obs)
    finally:
        env.close()
