"""The Gymnasium environments: the API checker, reproducible resets, episodes that end."""

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")
from gymnasium.utils.env_checker import check_env  # noqa: E402

from shoal.gym import DockingEnv, FormationEnv  # noqa: E402


def test_docking_env_passes_check_env(docking_world):
    env = DockingEnv(docking_world, max_episode_s=3.0)
    check_env(env, skip_render_check=True)


def test_formation_env_passes_check_env(formation_world):
    env = FormationEnv(formation_world, follower="f1", max_episode_s=3.0)
    check_env(env, skip_render_check=True)


def run_episode(env, seed):
    obs, _ = env.reset(seed=seed)
    env.action_space.seed(seed)
    observations, rewards = [obs], []
    while True:
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        observations.append(obs)
        rewards.append(reward)
        assert env.observation_space.contains(obs)
        if terminated or truncated:
            return np.array(observations), np.array(rewards), terminated, truncated, info


def test_a_random_docking_episode_ends_and_replays_bit_for_bit(docking_world):
    env = DockingEnv(docking_world, max_episode_s=3.0)
    obs_a, rew_a, term, trunc, info = run_episode(env, seed=11)
    assert term or trunc
    if trunc:
        assert info["t"] == pytest.approx(3.0)
    obs_b, rew_b, *_ = run_episode(env, seed=11)
    np.testing.assert_array_equal(obs_a, obs_b)
    np.testing.assert_array_equal(rew_a, rew_b)
    obs_c, *_ = run_episode(env, seed=12)
    assert obs_c.shape != obs_a.shape or not np.array_equal(obs_a, obs_c)


def test_a_random_formation_episode_ends(formation_world):
    env = FormationEnv(formation_world, follower="f1", max_episode_s=2.0)
    _, rewards, term, trunc, info = run_episode(env, seed=3)
    assert term or trunc
    assert np.all(rewards <= 0.0)
    assert len(info["range_error_m"]) == 1


def test_docking_observations_are_the_navigation_not_the_truth(docking_world):
    env = DockingEnv(docking_world, randomize=False, max_episode_s=1.0)
    env.reset(seed=0)
    for _ in range(5):
        obs, *_ = env.step(np.zeros(3, np.float32))
    nav = env.sim.observation("remus")["nav"]
    truth = env.sim.truth("remus")
    assert obs.shape == env.observation_space.shape == (24,)
    assert obs[0] == np.float32(nav["depth"])  # the pressure sensor, with its noise
    assert obs[0] != np.float32(truth["position"][2])
    assert obs[11] == 1.0  # the station is tracked (from the camera)
