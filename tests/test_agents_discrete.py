"""Binned actions (falter_gym.agents.discrete): set-points by hand, and a binned BC policy that imitates."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from gymnasium import spaces

from falter_gym.agents import evaluation
from falter_gym.agents.config import EnvSpec
from falter_gym.agents.discrete import binned_space, bins_of, from_bins, space_bins, to_bins
from falter_gym.agents.imitate import Dataset, imitate
from falter_gym.agents.policies import SB3Policy
from falter_gym.agents.train import train
from falter_gym.config import ConfigError
from tests.test_agents import HALL_ENV, SMALL_NET, imitate_cfg, train_cfg

BOX = spaces.Box(-1.0, 1.0, (4,), np.float32)


def test_set_points_by_hand() -> None:
    # 5 bins: set-points -1, -0.5, 0, 0.5, 1; nearest wins, 0.25 rounds half to even (bin 2), 0.3 to bin 3.
    a = np.array([-1.0, -0.6, 0.0, 0.3, 1.0, 0.25, -0.2, 1.7])
    np.testing.assert_array_equal(to_bins(a, 5), [0, 1, 2, 3, 4, 2, 2, 4])
    np.testing.assert_array_equal(from_bins(np.array([0, 1, 2, 3, 4]), 5), [-1.0, -0.5, 0.0, 0.5, 1.0])
    assert from_bins(to_bins(np.array([0.6]), 11), 11)[0] == pytest.approx(0.6)  # a set-point maps to itself
    assert from_bins(np.array([5]), 11).dtype == np.float32


def test_binned_space_and_its_errors() -> None:
    space = binned_space(BOX, 11)
    assert isinstance(space, spaces.MultiDiscrete) and space.nvec.tolist() == [11] * 4
    assert bins_of(space, BOX) == 11 and bins_of(BOX, BOX) == 0
    assert space_bins(space) == 11 and space_bins(BOX) == 0
    assert bins_of(spaces.MultiDiscrete([11, 11, 11]), BOX) is None  # one dimension short
    assert bins_of(spaces.MultiDiscrete([11, 11, 11, 9]), BOX) is None  # unequal bins
    with pytest.raises(ValueError, match="odd numbers >= 3"):
        binned_space(BOX, 4)
    with pytest.raises(ValueError, match=r"\[-1, 1\]"):
        binned_space(spaces.Box(-2.0, 2.0, (4,), np.float32), 5)


def test_binned_bc_imitates_and_acts_on_set_points(tmp_path: Path) -> None:
    path = imitate(imitate_cfg(tmp_path, name="binned", policy={**SMALL_NET, "action_bins": 11}))
    log = json.loads(path.with_name("imitation_log.json").read_text())
    assert log[0]["val_error"] < 0.5 * log[0]["untrained_val_error"]
    env = evaluation.make_env(EnvSpec(**HALL_ENV))
    policy = SB3Policy.load(path, env)
    assert policy.action_bins == 11 and isinstance(policy.model.action_space, spaces.MultiDiscrete)
    data = Dataset.load(path.with_name("dataset.npz"))
    batch = {"depth": data.depth[:32], "state": data.state[:32]}
    action, _ = policy.predict(batch)
    assert action.shape == (32, 4) and action.dtype == np.float32
    np.testing.assert_allclose(action * 5.0, np.rint(action * 5.0), atol=1e-5)  # on the set-points k/5
    # A binned policy flies the env through the evaluation code path (continuous actions in its box).
    result = evaluation.evaluate(str(path), EnvSpec(**HALL_ENV), [1_000_000])[0]
    assert result.steps >= 1
    env.close()
    with pytest.raises(ConfigError, match="action_bins > 0 is supported by falter imitate only"):
        train(train_cfg(tmp_path, name="ppo_binned", policy={**SMALL_NET, "action_bins": 5}))


def test_action_bins_must_be_odd() -> None:
    with pytest.raises(ValueError, match="policy.action_bins 4: allowed values"):
        imitate_cfg(Path("/tmp"), policy={**SMALL_NET, "action_bins": 4})
