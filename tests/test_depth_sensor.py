"""The Kinect model: z-depth, clamping, encoding, and agreement of both backends with rayTestBatch."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pybullet as pb
import pytest

from falter_gym import depth_to_metres, encode_depth
from falter_gym.envs.raycast import beam_directions
from falter_gym.envs.sensor import SensorConfig, add_noise, clamp_depth
from tests.conftest import HALL

BACKENDS = ["raycast", "tiny"]
EAST_WALL_X = 11.5  # [m], HALL's east wall face


def _hall(backend: str):
    env = gym.make(
        "falter_gym/Rooms-v0", scenario="map", map_text=HALL, map_cell_size=0.5, depth_backend=backend
    ).unwrapped
    env.reset(seed=0)
    return env


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize(("distance", "reads"), [(2.0, 2.0), (5.0, 3.0), (0.5, 0.9)])
def test_flat_wall_reads_its_clamped_distance(backend, distance, reads):
    env = _hall(backend)
    cam_x = env.vehicle.camera_offset[0]
    obs = env.place((EAST_WALL_X - distance - cam_x, 2.25, 1.5), 0.0)
    depth = env.sensor.depth()
    assert np.abs(depth - reads).max() <= 0.01
    # The uint8 observation decodes to the same within the encoding step.
    assert np.abs(depth_to_metres(obs["depth"][0]) - reads).max() <= 0.01
    env.close()


@pytest.mark.parametrize("backend", BACKENDS)
def test_backend_agrees_with_ray_test_batch_on_a_generated_room(backend):
    env = gym.make("falter_gym/Rooms-v0", depth_backend=backend).unwrapped
    env.reset(seed=3)
    for _ in range(10):
        env.step(np.array([0.5, 0.1, 0.0, 0.3], dtype=np.float32))
    origin, rot = env.camera_pose()
    env.sensor.capture(origin, rot)
    ours = env.sensor.raw()
    # Move the copter out of the way so the rays only see the world.
    pb.resetBasePositionAndOrientation(env.copter.body_id, [0, 0, -50], [0, 0, 0, 1], physicsClientId=env.client)
    cfg = env.cfg.sensor
    rays = env.scene.ray_depth(origin, rot, beam_directions(cfg.width, cfg.height), cfg.max_range)
    both = np.isfinite(ours) & np.isfinite(rays)
    assert (np.isfinite(ours) == np.isfinite(rays)).mean() > 0.995
    # Bullet reports hits up to ~1 mm short of a surface; silhouettes may differ by a pixel.
    err = np.abs(ours - rays)[both]
    assert (err <= 0.01).mean() > 0.995
    assert np.median(err) < 0.002
    env.close()


def test_backends_agree_with_each_other_within_2_mm():
    env = gym.make("falter_gym/Rooms-v0", depth_backend="tiny").unwrapped
    ray = gym.make("falter_gym/Rooms-v0", depth_backend="raycast").unwrapped
    for seed in (0, 1):
        env.reset(seed=seed)
        ray.reset(seed=seed)
        origin, rot = env.camera_pose()
        env.sensor.capture(origin, rot)
        ray.sensor.capture(origin, rot)
        a, b = env.sensor.depth(), ray.sensor.depth()
        assert (np.abs(a - b) <= 0.002).mean() > 0.99
    env.close()
    ray.close()


def test_encoding_round_trip_and_limits():
    d = np.linspace(0.0, 10.0, 1001)
    u8 = encode_depth(d)
    assert u8.dtype == np.uint8 and u8.min() == 0 and u8.max() == 255
    back = depth_to_metres(u8)
    assert np.abs(back - np.clip(d, 0.9, 3.0)).max() <= (3.0 - 0.9) / 510 + 1e-6


def test_clamp_flags_beyond_max_range_as_far():
    cfg = SensorConfig()
    raw = np.array([0.1, 0.9, 2.0, 3.5, 6.9, 7.5, np.inf])
    assert clamp_depth(raw, cfg).tolist() == pytest.approx([0.9, 0.9, 2.0, 3.0, 3.0, 3.0, 3.0])


def test_noise_is_deterministic_and_grows_with_depth():
    cfg = SensorConfig(noise=True, dropout=0.0)
    raw = np.concatenate([np.full((100, 100), 1.0), np.full((100, 100), 2.5)])
    a = add_noise(raw, cfg, np.random.default_rng(1))
    b = add_noise(raw, cfg, np.random.default_rng(1))
    assert np.array_equal(a, b)
    near, far = (a - raw)[:100].std(), (a - raw)[100:].std()
    assert far / near == pytest.approx(2.5**2, rel=0.15)


def test_noisy_env_is_deterministic_under_the_seed():
    def first_obs(seed):
        env = gym.make("falter_gym/Rooms-v0", sensor={"noise": True})
        obs, _ = env.reset(seed=seed)
        env.close()
        return obs["depth"]

    assert np.array_equal(first_obs(4), first_obs(4))


def test_sensor_config_rejects_inconsistent_ranges():
    with pytest.raises(ValueError, match="min_depth < max_depth"):
        SensorConfig(min_depth=3.0, max_depth=2.0)
