"""Determinism, flight dynamics, collisions and termination of the FALTER env."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from falter_gym.config import ConfigError


def _rollout(seed: int, actions: np.ndarray):
    env = gym.make("falter_gym/Rooms-v0")
    obs, info = env.reset(seed=seed)
    out = [(obs["depth"].copy(), obs["state"].copy(), 0.0, info["position"].copy())]
    for act in actions:
        obs, reward, terminated, truncated, info = env.step(act)
        out.append((obs["depth"].copy(), obs["state"].copy(), reward, info["position"].copy()))
        if terminated or truncated:
            obs, info = env.reset()
    env.close()
    return out


def test_same_seed_same_trajectory_for_100_steps():
    actions = np.random.default_rng(5).uniform(-1, 1, (120, 4)).astype(np.float32)
    a, b = _rollout(11, actions), _rollout(11, actions)
    for (d1, s1, r1, p1), (d2, s2, r2, p2) in zip(a, b):
        assert np.array_equal(d1, d2)
        assert np.array_equal(s1, s2)
        assert r1 == r2
        assert np.array_equal(p1, p2)


def test_different_seeds_give_different_worlds():
    env = gym.make("falter_gym/Rooms-v0").unwrapped
    env.reset(seed=1)
    w1 = env.world
    env.reset(seed=2)
    w2 = env.world
    assert w1.primitives.boxes.shape != w2.primitives.boxes.shape or not np.allclose(
        w1.primitives.boxes, w2.primitives.boxes
    )
    assert not np.allclose(w1.start, w2.start)
    env.close()


def test_hover_holds_position_for_10_s(hall_env):
    env = hall_env
    start = env.copter.position()
    zero = np.zeros(4, dtype=np.float32)
    positions = []
    for _ in range(10 * 15):
        _, _, terminated, _, info = env.step(zero)
        assert not terminated
        positions.append(info["position"])
    p = np.array(positions)
    assert np.abs(p[:, 2] - start[2]).max() < 0.05
    assert np.linalg.norm(p[:, :2] - start[:2], axis=1).max() < 0.10


def test_full_forward_reaches_90_percent_of_max_speed_within_2_s(hall_env):
    env = hall_env
    env.place((1.25, 2.25, 1.5), 0.0)
    forward = np.array([1.0, 0.0, 0.0, 0.0], dtype=np.float32)
    speeds = []
    for _ in range(int(3.5 * 15)):
        _, _, terminated, _, info = env.step(forward)
        assert not terminated
        speeds.append(float(np.linalg.norm(info["velocity"][:2])))
    speeds = np.array(speeds)
    max_speed = env.cfg.max_speed
    assert speeds[: 2 * 15].max() >= 0.9 * max_speed
    assert speeds.max() <= 1.2 * max_speed  # bounded overshoot
    assert abs(speeds[-1] - max_speed) < 0.05 * max_speed


def test_yaw_rate_command_turns_the_copter(hall_env):
    env = hall_env
    yaw0 = env.copter.yaw()
    for _ in range(30):
        obs, _, _, _, info = env.step(np.array([0, 0, 0, 0.5], dtype=np.float32))
    rate = 0.5 * env.cfg.max_yaw_rate
    assert obs["state"][9] == pytest.approx(rate, rel=0.05)  # settled yaw rate
    turned = (info["yaw"] - yaw0 + np.pi) % (2 * np.pi) - np.pi
    assert 0.8 * rate * 2.0 < turned < rate * 2.0  # lags the set-point by the loop's time constant


def test_flying_into_a_wall_collides_before_the_centre_reaches_it(hall_env):
    env = hall_env
    wall_x = 11.5  # east wall face of HALL
    env.place((8.0, 3.4, 1.5), 0.0)  # beside the goal, which lies at y = 2.25
    forward = np.array([1.0, 0.0, 0.0, 0.0], dtype=np.float32)
    for _ in range(200):
        _, reward, terminated, truncated, info = env.step(forward)
        assert info["position"][0] < wall_x
        if terminated:
            break
    assert terminated and info["collision"] and not info["is_success"]
    assert info["position"][0] < wall_x - 0.3  # the guard touched first
    assert reward < -5.0


def test_reaching_the_goal_terminates_with_success(hall_env):
    env = hall_env
    goal = env.world.goal
    env.place((goal[0] - 1.0, goal[1], 1.5), 0.0)
    forward = np.array([0.6, 0.0, 0.0, 0.0], dtype=np.float32)
    for _ in range(60):
        _, reward, terminated, _, info = env.step(forward)
        if terminated:
            break
    assert info["is_success"] and not info["collision"]
    assert reward > 5.0


def test_progress_reward_is_positive_along_the_route(hall_env):
    env = hall_env
    total = 0.0
    for _ in range(20):
        _, reward, _, _, _ = env.step(np.array([0.8, 0, 0, 0], dtype=np.float32))
        total += reward
    assert total > 0.5


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_actions_raise(hall_env, bad):
    with pytest.raises(ValueError, match="finite"):
        hall_env.step(np.array([0.0, bad, 0.0, 0.0], dtype=np.float32))


def test_out_of_range_action_is_clipped_with_a_warning(hall_env):
    with pytest.warns(UserWarning, match="clipped"):
        hall_env.step(np.array([2.0, 0.0, 0.0, 0.0], dtype=np.float32))


def test_wrong_action_shape_raises(hall_env):
    with pytest.raises(ValueError, match="shape"):
        hall_env.step(np.zeros(3, dtype=np.float32))


def test_unknown_kwarg_names_the_key():
    with pytest.raises(ConfigError, match="sensor.widht") as err:
        gym.make("falter_gym/Rooms-v0", sensor={"widht": 80})
    assert "width" in str(err.value)


def test_bad_choice_names_allowed_values():
    with pytest.raises(ConfigError, match="depth_backend.*raycast, tiny"):
        gym.make("falter_gym/Rooms-v0", depth_backend="opengl")


def test_bad_yaml_key_fails_naming_the_key(tmp_path):
    cfg = tmp_path / "bad.yaml"
    cfg.write_text("world:\n  clutter:\n    pilars: [1, 2]\n")
    with pytest.raises(ConfigError, match="world.clutter.pilars"):
        gym.make("falter_gym/Rooms-v0", config=str(cfg))


def test_out_of_range_value_names_the_range():
    with pytest.raises(ConfigError, match="max_speed.*range"):
        gym.make("falter_gym/Rooms-v0", max_speed=-1.0)


def test_unknown_preset_lists_presets():
    with pytest.raises(ConfigError, match="default, easy, hard"):
        gym.make("falter_gym/Rooms-v0", config="impossible")


@pytest.mark.parametrize("preset", ["easy", "default", "hard"])
def test_presets_load_and_run(preset):
    env = gym.make("falter_gym/Rooms-v0", config=preset)
    obs, info = env.reset(seed=0)
    obs, *_ = env.step(env.action_space.sample())
    assert env.observation_space.contains(obs)
    env.close()


def test_resolution_override_changes_the_image():
    env = gym.make("falter_gym/Rooms-v0", sensor={"width": 80, "height": 60})
    obs, _ = env.reset(seed=0)
    assert obs["depth"].shape == (1, 60, 80)
    env.close()
