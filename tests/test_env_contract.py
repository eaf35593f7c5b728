"""Env contract tests, parametrised over every registered falter_gym id."""

from __future__ import annotations

import pickle
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.envs.registration import registry
from gymnasium.utils.env_checker import check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import falter_gym

IDS = sorted(k for k in registry if k.startswith("falter_gym/"))


def test_registry_holds_both_ids():
    assert set(IDS) == {"falter_gym/Rooms-v0", "falter_gym/Corridor-v0"} == set(falter_gym.ENV_IDS)
    for env_id in IDS:
        assert registry[env_id].max_episode_steps == falter_gym.ENV_IDS[env_id]["max_episode_steps"]


@pytest.mark.parametrize("env_id", IDS)
def test_checkers_pass_without_warnings(env_id):
    env = gym.make(env_id)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        # The render check would open render_mode="human" (the pybullet GUI), which needs an X display;
        # rgb_array rendering is tested below.
        check_env(env.unwrapped, skip_render_check=True)
        sb3_check_env(env.unwrapped)
    ours = [
        str(w.message)
        for w in caught
        if "falter_gym" in str(w.filename) or "gymnasium" in str(w.filename) or "stable_baselines3" in str(w.filename)
    ]
    assert ours == []
    env.close()


@pytest.mark.parametrize("env_id", IDS)
def test_make_with_module_prefix(env_id):
    env = gym.make(f"falter_gym:{env_id}")
    obs, info = env.reset(seed=1)
    assert env.observation_space.contains(obs)
    env.close()


@pytest.mark.parametrize("env_id", IDS)
def test_seeding_and_spaces(env_id):
    env = gym.make(env_id)
    a, _ = env.reset(seed=123)
    b, _ = env.reset(seed=123)
    c, _ = env.reset(seed=124)
    assert np.array_equal(a["depth"], b["depth"]) and np.array_equal(a["state"], b["state"])
    assert not np.array_equal(a["state"], c["state"])
    assert a["depth"].dtype == np.uint8 and a["depth"].shape == (1, 48, 64)
    for _ in range(5):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        assert env.observation_space.contains(obs)
        assert np.isfinite(reward)
        for key in ("is_success", "collision", "path_length", "shortest_path_length", "position", "yaw"):
            assert key in info
    env.close()


@pytest.mark.parametrize("env_id", IDS)
def test_pickle_round_trip_continues_the_episode(env_id):
    env = gym.make(env_id).unwrapped
    env.reset(seed=7)
    actions = np.random.default_rng(0).uniform(-1, 1, (12, 4)).astype(np.float32)
    for act in actions[:4]:
        env.step(act)
    clone = pickle.loads(pickle.dumps(env))
    for act in actions[4:]:
        o1, r1, t1, _, i1 = env.step(act)
        o2, r2, t2, _, i2 = clone.step(act)
        assert np.array_equal(o1["depth"], o2["depth"])
        np.testing.assert_allclose(o1["state"], o2["state"], atol=1e-5)
        assert r1 == pytest.approx(r2, abs=1e-5) and t1 == t2
    env.close()
    clone.close()


def test_rgb_render_shows_scene_and_map():
    env = gym.make("falter_gym/Rooms-v0", render_mode="rgb_array")
    env.reset(seed=3)
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    # Not a blank image: the chase view and the inset differ in content.
    assert frame.std() > 10
    env.close()


def test_human_render_without_display_fails_clearly(monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    with pytest.raises(gym.error.Error, match="X display"):
        gym.make("falter_gym/Rooms-v0", render_mode="human")
