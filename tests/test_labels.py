"""The expert's labels of a fine-tuning's own rollouts (``anchor.online_expert``): the wrapper that labels
each returned observation, the anchor's buffer of labelled rollout states and its minibatches."""

from __future__ import annotations

import copy
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from stable_baselines3.common.callbacks import BaseCallback, CallbackList

from falter_gym.agents.anchor import ExpertAnchor, OnlineLabels
from falter_gym.agents.config import AnchorParams
from falter_gym.agents.imitate import Dataset, obs_tensors
from falter_gym.agents.labels import EXPERT_ACTION, ExpertLabels
from falter_gym.agents.train import train
from falter_gym.baselines import FalterExpert
from falter_gym.config import ConfigError
from tests.conftest import HALL
from tests.test_agents import HALL_ENV, train_cfg

#: A steady action that drifts the copter across the hall (forward, a little left, no climb, a slow yaw).
DRIFT = np.array([0.6, 0.2, 0.0, 0.1], np.float32)


def test_expert_labels_are_the_experts_actions_on_the_observations_the_env_returns() -> None:
    """The reset's info labels the first observation, each step's the one it returns, with the expert's
    own predict on the same observation sequence (a fresh memory at the episode's start); the step that
    ends the episode carries no label, and the next reset starts a fresh memory."""
    env = ExpertLabels(
        gym.make("falter_gym/Rooms-v0", scenario="map", map_text=HALL, map_cell_size=0.5, max_episode_steps=25),
        "default",
    )
    shadow = FalterExpert.from_env(env, "default")
    for seed in (0, 1):  # two episodes: the second starts from a fresh memory, as the shadow's does
        obs, info = env.reset(seed=seed)
        state, start, steps, done = None, np.array([True]), 0, False
        while not done:
            expected, state = shadow.predict(obs, state, start)
            start = np.array([False])
            np.testing.assert_array_equal(info[EXPERT_ACTION], np.clip(expected, -1, 1).astype(np.float32))
            obs, _, terminated, truncated, info = env.step(DRIFT)
            steps += 1
            done = terminated or truncated
        assert steps == 25 and EXPERT_ACTION not in info  # truncated: the last observation is never acted on
    env.close()


def test_online_labels_keep_the_most_recent_states_in_a_ring() -> None:
    buffer = OnlineLabels(capacity=3)
    assert len(buffer) == 0
    for k in range(5):
        obs = {"depth": np.full((1, 2, 2), k, np.uint8), "state": np.full(3, k, np.float32)}
        buffer.add(obs, np.full(4, k / 10, np.float32))
    data = buffer.dataset()
    assert len(buffer) == len(data) == 3 and data.map is None
    assert sorted(data.depth[:, 0, 0, 0].tolist()) == [2, 3, 4]  # samples 0 and 1 were overwritten
    np.testing.assert_allclose(data.action[:, 0] * 10, data.state[:, 0])  # each label stays with its state
    with pytest.raises(ValueError, match="rollout observation keys"):
        buffer.add({"depth": np.zeros((1, 2, 2), np.uint8)}, np.zeros(4, np.float32))


def _dataset(n: int) -> Dataset:
    return Dataset(
        depth=np.zeros((n, 1, 2, 2), np.uint8),
        state=np.zeros((n, 3), np.float32),
        action=np.zeros((n, 4), np.float32),
        episode=np.zeros(n, np.int64),
    )


def test_anchor_minibatches_mix_the_dataset_and_the_online_labels_by_online_fraction() -> None:
    params = AnchorParams(dataset="d.npz", online_expert="default", batch_size=16, online_fraction=0.25)
    anchor = ExpertAnchor(_dataset(100), params, seed=0)
    assert anchor.online is not None
    assert [n for _, n in anchor._sources()] == [16]  # no labelled rollout state yet: the dataset alone
    for _ in range(2):
        anchor.online.add({"depth": np.zeros((1, 2, 2), np.uint8), "state": np.zeros(3, np.float32)}, np.zeros(4))
    assert [(len(d), n) for d, n in anchor._sources()] == [(100, 14), (2, 2)]  # the online share, capped
    for _ in range(10):
        anchor.online.add({"depth": np.zeros((1, 2, 2), np.uint8), "state": np.zeros(3, np.float32)}, np.zeros(4))
    assert [(len(d), n) for d, n in anchor._sources()] == [(100, 12), (12, 4)]  # a quarter of 16
    online_only = ExpertAnchor(None, AnchorParams(online_expert="default", batch_size=16), seed=0)
    assert online_only._sources() == []  # nothing to fit yet: the step is skipped
    with pytest.raises(ValueError, match="anchor.dataset or anchor.online_expert"):
        ExpertAnchor(None, AnchorParams(), seed=0)


class _Recorder(BaseCallback):
    """Records, per rollout step, each env's unnormalised new observation, label and done flag."""

    def __init__(self) -> None:
        super().__init__()
        self.rows: list[tuple[dict[str, np.ndarray], np.ndarray | None, bool]] = []
        self.initial: dict | None = None

    def _on_training_start(self) -> None:
        self.initial = copy.deepcopy(self.model.policy.state_dict())

    def _on_step(self) -> bool:
        obs = self.model.get_vec_normalize_env().get_original_obs()
        for i, info in enumerate(self.locals["infos"]):
            self.rows.append(
                ({k: v[i].copy() for k, v in obs.items()}, info.get(EXPERT_ACTION), self.locals["dones"][i])
            )
        return True


def test_the_online_anchor_stores_each_rollout_state_with_its_label_and_fits_them(tmp_path: Path) -> None:
    """A PPO run with ``anchor.online_expert`` only: every rollout step's unnormalised observation goes
    into the buffer with the expert's label of that very observation (episode ends left out); the anchor's
    steps on them lower its loss; the run saves the labelling expert's resolved preset."""
    import csv

    import falter_gym.agents.train as train_module

    recorder = _Recorder()
    anchors: list[ExpertAnchor] = []
    original = train_module.CallbackList

    def spy(callbacks: list[BaseCallback]) -> CallbackList:
        anchors.extend(c for c in callbacks if isinstance(c, ExpertAnchor))
        return original([recorder, *callbacks])

    cfg = train_cfg(
        tmp_path, name="online", total_timesteps=384, checkpoint_freq=0, env={**HALL_ENV, "max_episode_steps": 40},
        ppo={"n_steps": 64, "batch_size": 64, "n_epochs": 1, "learning_rate": 0.0},
        anchor={"online_expert": "default_s39", "steps": 10, "batch_size": 32, "learning_rate": 3e-3},
    )  # fmt: skip
    # (default_s39: with session 40's speed-rise limit the labels of these 40-step episodes start from hover
    # in ramps, and the anchor's error fell by 16 %, not the 20 % asserted below.)
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(train_module, "CallbackList", spy)
        train(cfg)
    (anchor,) = anchors
    assert anchor.online is not None
    labelled = [(obs, label) for obs, label, done in recorder.rows if not done]
    assert len(anchor.online) == len(labelled) and len(labelled) < len(recorder.rows) == 384  # some ends
    assert all(label is not None for _, label in labelled)
    data = anchor.online.dataset()
    # The buffer is not full: its slot order is the arrival order.
    np.testing.assert_array_equal(data.depth, np.stack([obs["depth"] for obs, _ in labelled]))
    np.testing.assert_array_equal(data.state, np.stack([obs["state"] for obs, _ in labelled]))
    np.testing.assert_array_equal(data.action, np.stack([label for _, label in labelled]))
    with open(tmp_path / "online" / "progress.csv") as f:
        rows = [row for row in csv.DictReader(f) if row.get("anchor/loss")]
    assert len(rows) == 2  # two updates were followed by a rollout: two anchor rounds
    # PPO's learning rate is 0: only the anchor moved the actor, toward the labels (the untouched start:
    # mean action ~0, against labels of mean forward ~0.4).
    policy, norm = anchor.model.policy, anchor.model.get_vec_normalize_env()
    obs = obs_tensors(data, np.arange(len(data)), norm, policy.device)

    def error() -> float:
        with th.no_grad():
            mean = policy.get_distribution(obs).distribution.mean.numpy()
        return float(((mean - data.action) ** 2).mean())

    anchored = error()
    policy.load_state_dict(recorder.initial)
    assert anchored < 0.8 * error()
    assert (tmp_path / "online" / "expert.yaml").is_file()


def test_an_unknown_online_expert_is_refused_naming_the_field(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match=r"anchor.online_expert: unknown expert preset 'nope'; allowed values"):
        train(train_cfg(tmp_path, anchor={"online_expert": "nope"}))
    with pytest.raises(ConfigError, match="anchor.online_expert"):
        train_cfg(tmp_path, algo="sac", anchor={"online_expert": "default"})
    with pytest.raises(ConfigError, match="online_fraction"):
        train_cfg(tmp_path, anchor={"online_expert": "default", "online_fraction": 1.5})
