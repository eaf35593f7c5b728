"""The egocentric memory image of memory-map policies (falter_gym.agents.memory): golden pixels on a
hand-made map, the mapper's memory equals the expert's own, and imitation trains, saves and loads a
memory-map policy that keeps its memory in predict's recurrent state."""

from __future__ import annotations

import json
import math
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3 import PPO

from falter_gym.agents import evaluation
from falter_gym.agents.config import EnvSpec
from falter_gym.agents.imitate import Dataset, collect, imitate
from falter_gym.agents.memory import (
    FREE,
    MAP_KEY,
    OCCUPIED,
    TRAIL_FIRST,
    TRAIL_FULL,
    UNSEEN,
    MemoryMapper,
    behind_cells,
    dwell_pixels,
    egocentric_image,
    has_trail,
    map_space,
)
from falter_gym.agents.policies import ModelFileError, PolicyCarry, SB3Policy
from falter_gym.agents.train import train
from falter_gym.baselines import FalterExpert
from falter_gym.planning.obstacle_map import ObstacleMap
from tests.test_agents import HALL_ENV, SMALL_NET, imitate_cfg, train_cfg

SIZE = 48


def hand_map() -> ObstacleMap:
    """Bands (1.5, 0.7, 2.3) m at 0.1 m; one obstacle cell 1.0 m east (band 1.5 m), one 0.5 m north
    (band 0.7 m), the copter's cell (0.05, 0.05) observed free in band 1.5 m."""
    m = ObstacleMap.empty(64.0, 0.1, (1.5, 0.7, 2.3), 0.25)
    for band, xy in ((0, (1.05, 0.05)), (1, (0.05, 0.55))):
        r, c = m.to_cell(np.array(xy))
        m.counts[band, r, c] = 2
    r, c = m.to_cell(np.array([0.05, 0.05]))
    m.seen[0, r, c] = True
    return m


def test_egocentric_image_golden_pixels_heading_up_left_is_left() -> None:
    """Channels lowest band first (0.7, 1.5, 2.3 m); the copter at row size - behind - 0.5, column
    size/2 - 0.5 (pixel centres); heading up, left on the left; 0.1 m per pixel. Hand-computed:
    yaw 0: 1.0 m ahead -> 9.5 rows above the copter (row 26), column 24; 0.5 m left -> row 36, column 19.
    yaw 90 deg (facing north): the east cell is 1.0 m to the right (row 36, column 33), the north one
    0.5 m ahead (row 31, column 23)."""
    m = hand_map()
    p = np.array([0.05, 0.05])
    assert behind_cells(SIZE) == 12
    img = egocentric_image(m, p, 0.0, SIZE, 2, [1, 0, 2])
    assert img.shape == (3, SIZE, SIZE) and img.dtype == np.uint8
    assert np.argwhere(img[1] == OCCUPIED).tolist() == [[26, 24]]
    assert np.argwhere(img[0] == OCCUPIED).tolist() == [[36, 19]]
    assert not (img[2] == OCCUPIED).any() and (img[2] == UNSEEN).all()
    assert (img[1] == FREE).sum() == 1 and img[1, 36, 24] == FREE  # the observed own cell
    img = egocentric_image(m, p, math.pi / 2, SIZE, 2, [1, 0, 2])
    assert np.argwhere(img[1] == OCCUPIED).tolist() == [[36, 33]]
    assert np.argwhere(img[0] == OCCUPIED).tolist() == [[31, 23]]
    # One hit is below the threshold; the map's edge counts as occupied.
    assert not (egocentric_image(m, p, 0.0, SIZE, 3, [1, 0, 2]) == OCCUPIED).any()
    edge = egocentric_image(m, np.array([31.95, 0.05]), 0.0, SIZE, 2, [1, 0, 2])
    assert (edge[:, :, 24] == OCCUPIED)[:, :10].all() and (edge[:, 36, 24] != OCCUPIED).all()


def test_trail_channel_golden_pixels_dwell_scale_and_channel_count() -> None:
    """The trail channel, last: a cell flown through once reads TRAIL_FIRST, the copter's own cell after
    45 frames 64 + 44 steps of 191/47 = 242.8 -> 243, 255 from TRAIL_FULL frames on, 0 where it
    never was; 1.0 m behind the copter at yaw 0 is 9.5 rows below it (row 46, column 24); the band channels
    are those of the image without the trail."""
    assert dwell_pixels(np.array([0, 1, 45, TRAIL_FULL, 1000])).tolist() == [0, TRAIL_FIRST, 243, 255, 255]
    m = hand_map()
    p = np.array([0.05, 0.05])
    dwell = np.zeros((m.size, m.size), np.uint16)
    dwell[tuple(m.to_cell(p))] = 45
    dwell[tuple(m.to_cell(np.array([-0.95, 0.05])))] = 1
    img = egocentric_image(m, p, 0.0, SIZE, 2, [1, 0, 2], dwell)
    assert img.shape == (4, SIZE, SIZE)
    assert np.array_equal(img[:3], egocentric_image(m, p, 0.0, SIZE, 2, [1, 0, 2]))
    assert sorted(map(tuple, np.argwhere(img[3] > 0).tolist())) == [(36, 24), (46, 24)]
    assert img[3, 36, 24] == 243 and img[3, 46, 24] == TRAIL_FIRST
    assert has_trail(map_space(4, SIZE)) and not has_trail(map_space(3, SIZE))
    with pytest.raises(ValueError, match="allowed values: 3 .* or 4"):
        has_trail(map_space(5, SIZE))


def test_mapper_memory_equals_the_experts_own_and_walls_show_as_occupied() -> None:
    """Flown by the expert, the mapper's memory (observe only) holds exactly the expert's obstacle counts
    in the bands they share (the image keeps three bands, configs/expert/memory_map.yaml; the expert plans
    with a fourth at 2.55 m) while the expert plans with its mapping planner; the known floor map's walls
    are occupied pixels."""
    env = evaluation.make_env(EnvSpec(id="falter_gym/Rooms-v0"))
    expert = FalterExpert.from_env(env)
    mapper, trailed = MemoryMapper.from_env(env, SIZE), MemoryMapper.from_env(env, SIZE, trail=True)
    obs, _ = env.reset(seed=1_000_000)
    state, maps, tmaps, start = None, None, None, np.array([True])
    for _ in range(60):
        action, state = expert.predict(obs, state, start)
        image, maps = mapper.push(obs["depth"][None], obs["state"][None], start, maps)
        timage, tmaps = trailed.push(obs["depth"][None], obs["state"][None], start, tmaps)
        start = np.array([False])
        obs, *_ = env.step(action)
    env.close()
    # The trail: every frame counted once, in the copter's cell; the bands as without it.
    assert timage.shape == (1, 4, SIZE, SIZE) and np.array_equal(timage[:, :3], image)
    row, col = SIZE - behind_cells(SIZE), SIZE // 2  # the pixels round the copter's position
    assert tmaps[0].dwell.sum() == 60 and timage[0, 3, row - 1 : row + 1, col - 1 : col + 1].any()
    mine, theirs = maps[0].obstacles, state[0].obstacles
    assert mine.band_centres == (1.5, 0.7, 2.3) and theirs.band_centres == (1.5, 0.7, 2.3, 2.55)
    assert mine.counts.sum() > 0 and np.array_equal(mine.counts, theirs.counts[:3])
    assert np.array_equal(mine.known, theirs.known) and mine.known.any()
    assert image.shape == (1, 3, SIZE, SIZE) and (image == OCCUPIED).any() and (image == FREE).any()
    assert maps[0].dwell is None
    with pytest.raises(ValueError, match="allowed values: >= 36"):
        MemoryMapper(expert, 20)


def test_memory_map_imitation_trains_loads_and_keeps_its_memory(tmp_path: Path) -> None:
    """BC of a memory-map policy: the dataset records (N, 3, 48, 48) images, the held-out action error
    falls, SB3Policy.load builds the mapper from the model's space and keeps the memories in the
    recurrent state (new at episode starts), evaluation runs, PPO fine-tunes it, and a too small image is
    refused with a clear error."""
    path = imitate(imitate_cfg(tmp_path, name="bcmap", policy={**SMALL_NET, "memory_map": SIZE}))
    log = json.loads(path.with_name("imitation_log.json").read_text())
    assert log[0]["val_error"] < 0.5 * log[0]["untrained_val_error"]
    data = Dataset.load(path.with_name("dataset.npz"))
    assert data.map is not None and data.map.shape == (len(data), 3, SIZE, SIZE)
    env = evaluation.make_env(EnvSpec(**HALL_ENV))
    policy = SB3Policy.load(path, env)
    assert policy.mapper is not None and policy.model.observation_space[MAP_KEY].shape == (3, SIZE, SIZE)
    obs, _ = env.reset(seed=1_000_000)
    action, carry = policy.predict(obs, None, np.array([True]))
    assert isinstance(carry, PolicyCarry) and carry.stack is None and len(carry.memories) == 1
    first = carry.memories[0]
    for _ in range(5):
        obs, *_ = env.step(action)
        action, carry = policy.predict(obs, carry, np.array([False]))
    assert carry.memories[0] is first and first.obstacles.seen.sum() > 0
    _, carry = policy.predict(obs, carry, np.array([True]))
    assert carry.memories[0] is not first
    assert evaluation.evaluate(str(path), EnvSpec(**HALL_ENV), [1_000_000])[0].steps > 0
    # PPO fine-tunes it on envs whose observation carries the same image (MemoryMapObservation).
    tuned = train(train_cfg(tmp_path, name="ppomap", policy={**SMALL_NET, "memory_map": SIZE}, init_from=str(path)))
    assert SB3Policy.load(tuned, env).mapper is not None
    env.close()
    with pytest.raises(ValueError, match="memory_map"):
        imitate_cfg(tmp_path, name="bad", policy={**SMALL_NET, "memory_map": 20})


class SpacesEnv(gym.Env):
    """An env of the given spaces only, to build a model of a foreign observation space."""

    def __init__(self, observation_space: gym.Space, action_space: gym.Space) -> None:
        self.observation_space, self.action_space = observation_space, action_space


def test_trail_policy_records_loads_and_refuses_a_foreign_channel_count(tmp_path: Path) -> None:
    """BC with policy.memory_trail: the dataset records 4-channel images whose last channel is the trail,
    SB3Policy.load reads the trail from the model's channel count, and an image of another channel count
    is a clear ModelFileError; the trail needs a memory map."""
    path = imitate(
        imitate_cfg(tmp_path, name="bctrail", epochs=1, policy={**SMALL_NET, "memory_map": SIZE, "memory_trail": True})
    )
    data = Dataset.load(path.with_name("dataset.npz"))
    assert data.map is not None and data.map.shape == (len(data), 4, SIZE, SIZE)
    assert set(np.unique(data.map[:, 3])) - {0} and (data.map[:, 3] == 0).any()
    env = evaluation.make_env(EnvSpec(**HALL_ENV))
    policy = SB3Policy.load(path, env)
    assert policy.mapper is not None and policy.mapper.trail and policy.mapper.space().shape == (4, SIZE, SIZE)
    obs, _ = env.reset(seed=1_000_000)
    _, carry = policy.predict(obs, None, np.array([True]))
    assert carry.memories[0].dwell is not None and carry.memories[0].dwell.sum() == 1
    foreign = gym.spaces.Dict({**env.observation_space.spaces, MAP_KEY: map_space(5, SIZE)})
    PPO("MultiInputPolicy", SpacesEnv(foreign, env.action_space), n_steps=64, device="cpu").save(
        tmp_path / "foreign.zip"
    )
    with pytest.raises(ModelFileError, match="foreign.zip: memory image of 5 channels: allowed values: 3"):
        SB3Policy.load(tmp_path / "foreign.zip", env)
    env.close()
    with pytest.raises(ValueError, match="memory_trail: true needs policy.memory_map"):
        imitate_cfg(tmp_path, name="bad", policy={**SMALL_NET, "memory_trail": True})


def test_dagger_collection_shows_the_learner_every_frame_with_the_datasets_image(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """In a DAgger round (beta 0.5) the learner is asked on every step, also those the expert flies, with
    the memory image the dataset records at that step; and its actions there are those it takes when it
    renders the image itself from every frame (SB3Policy's own mapper), as in evaluation."""
    path = imitate(imitate_cfg(tmp_path, name="bcmap2", epochs=2, policy={**SMALL_NET, "memory_map": SIZE}))
    seen: list[tuple[dict, np.ndarray]] = []
    predict = SB3Policy.predict

    def recording(self: SB3Policy, observation: dict, *args: object, **kwargs: object) -> tuple:
        action, carry = predict(self, observation, *args, **kwargs)
        seen.append(({k: np.array(v) for k, v in observation.items()}, np.array(action)))
        return action, carry

    monkeypatch.setattr(SB3Policy, "predict", recording)
    data, stats = collect(EnvSpec(**HALL_ENV), "default", str(path), 0.5, 40, 0, SIZE, False, None, None, False, [7])
    monkeypatch.undo()
    assert len(seen) == len(data) == stats[0]["steps"] == 40
    assert all(np.array_equal(obs[MAP_KEY], image) for (obs, _), image in zip(seen, data.map))
    assert all(np.array_equal(obs["depth"], depth) for (obs, _), depth in zip(seen, data.depth))
    # The same learner without the collection's image renders its own from the same frames: same actions.
    env = evaluation.make_env(EnvSpec(**HALL_ENV))
    own, carry = SB3Policy.load(path, env), None
    env.reset(seed=7)  # the mapper reads the episode's known floor map from the env
    for i, (obs, action) in enumerate(seen):
        plain = {k: v for k, v in obs.items() if k != MAP_KEY}
        mine, carry = own.predict(plain, carry, np.array([i == 0]))
        np.testing.assert_array_equal(mine, action)
    assert carry.memories is not None and len(carry.memories) == 1
    env.close()
