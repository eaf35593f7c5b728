"""Imitation of a recurrent (LSTM) policy: golden windows, the fit's sequence layout against step-by-step
flight, a memory task a feed-forward policy cannot learn, and the saved model flying with its state."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch

from falter_gym.agents import evaluation
from falter_gym.agents.config import EnvSpec, PolicyNet
from falter_gym.agents.imitate import Dataset, action_error, bc_fit, imitate, imitation_model
from falter_gym.agents.policies import PolicyCarry, SB3Policy
from falter_gym.agents.recurrent import episode_starts, is_recurrent, sequence_windows, window_distribution
from falter_gym.agents.train import train
from falter_gym.config import ConfigError
from tests.test_agents import HALL_ENV, SMALL_NET, imitate_cfg, train_cfg


def test_episode_starts_and_windows_golden() -> None:
    assert episode_starts(np.array([5, 5, 7, 7, 7, 5])).tolist() == [True, False, True, False, False, True]
    rng = np.random.default_rng(0)
    offset = int(np.random.default_rng(0).integers(4))  # the offset sequence_windows draws first
    windows = sequence_windows(20, seq_len=4, burn_in=2, rng=rng)
    # Fitted parts [2 + o + 4j, 2 + o + 4j + 4) inside [0, 20), each preceded by its 2 burn-in steps.
    first = list(range(2 + offset, 20 - 4 + 1, 4))
    assert sorted(w[2] for w in windows) == first
    for w in windows:
        assert w.tolist() == list(range(w[0], w[0] + 6))
    fitted = np.sort(windows[:, 2:].ravel())
    assert fitted.tolist() == list(range(first[0], first[-1] + 4))  # every fitted step once
    assert sequence_windows(5, seq_len=4, burn_in=2, rng=rng).shape == (0, 6)
    with pytest.raises(ValueError, match="seq_len"):
        sequence_windows(20, seq_len=0, burn_in=2, rng=rng)


def _hall_dataset(n_episodes: int, length: int, seed: int = 0) -> Dataset:
    """Synthetic episodes of ``length`` steps on the hall's spaces: blank depth, a cue +-1 in state[0] at
    each episode's first step only, and the expert's vertical command (action[2]) the cue on every step."""
    rng = np.random.default_rng(seed)
    cue = rng.choice([-1.0, 1.0], n_episodes)
    n = n_episodes * length
    state = np.zeros((n, 15), np.float32)
    state[::length, 0] = cue
    action = np.zeros((n, 4), np.float32)
    action[:, 2] = np.repeat(cue, length)
    depth = np.zeros((n, 1, 48, 64), np.uint8)
    return Dataset(depth, state, action, np.repeat(np.arange(n_episodes), length))


def test_an_lstm_learns_what_the_episode_showed_at_its_start_and_a_feed_forward_policy_cannot(
    tmp_path: Path,
) -> None:
    """The expert's command all episode long is a cue shown only at the episode's first step: the LSTM
    fitted on burned-in windows (burn_in >= the episode length, so every window's fitted steps follow
    their episode's start) reproduces it on held-out episodes; the same fit without an LSTM stays at the
    error of guessing (the cue's variance, 1 per step of that action dimension = 0.25 over four)."""
    data, held_out = _hall_dataset(60, 8, seed=0), _hall_dataset(20, 8, seed=1)
    errors = {}
    for lstm in (0, 16):
        cfg = imitate_cfg(
            tmp_path, name=f"cue{lstm}", policy={**SMALL_NET, "lstm_hidden": lstm}, epochs=30, seq_len=8,
            burn_in=8, batch_size=32, learning_rate=3e-3, select_best_epoch=False,
        )  # fmt: skip
        torch.manual_seed(0)
        model, norm = imitation_model(cfg)
        assert is_recurrent(model) == bool(lstm)
        norm.obs_rms["state"].update(data.state.astype(np.float64))
        bc_fit(model, norm, data, cfg, np.random.default_rng(0))
        errors[lstm] = action_error(model, norm, held_out)
        if lstm:  # SB3Policy flies it step by step (its LSTM state in predict's state) as action_error does
            policy, state, flown = SB3Policy(model, norm), None, []
            for i in range(16):  # the first two held-out episodes
                obs = {"depth": held_out.depth[i], "state": held_out.state[i]}
                action, state = policy.predict(obs, state, np.array([i % 8 == 0]))
                flown.append(action)
            first_two = Dataset(*(getattr(held_out, k)[:16] for k in ("depth", "state", "action", "episode")))
            flown_error = float(np.mean((np.array(flown) - held_out.action[:16]) ** 2))
            assert flown_error == pytest.approx(action_error(model, norm, first_two), abs=1e-6)
        norm.close()
    assert errors[0] > 0.15  # the feed-forward policy cannot tell the cue after the first step
    assert errors[16] < 0.2 * errors[0]


def test_fitted_windows_see_what_step_by_step_flight_sees(tmp_path: Path) -> None:
    """window_distribution on windows laid out sequence-major (one of them crossing an episode start) gives
    the fitted steps the means the policy's own predict gives, fed the same steps one at a time from a zero
    state at the window's start and reset at the episode start."""
    cfg = imitate_cfg(tmp_path, name="layout", policy={**SMALL_NET, "lstm_hidden": 8})
    torch.manual_seed(1)
    model, norm = imitation_model(cfg)
    data = _hall_dataset(6, 5, seed=2)
    data.state[:] += np.random.default_rng(3).normal(size=data.state.shape).astype(np.float32)
    norm.obs_rms["state"].update(data.state.astype(np.float64))
    windows, burn_in = np.array([[3, 4, 5, 6, 7, 8], [10, 11, 12, 13, 14, 15]]), 2  # 5 and 10, 15 start episodes
    starts = episode_starts(data.episode)
    obs = {
        "depth": torch.as_tensor(data.depth[windows.ravel()]),
        "state": torch.as_tensor(norm.normalize_obs({"state": data.state[windows.ravel()]})["state"]),
    }
    flags = torch.as_tensor(starts[windows.ravel()], dtype=torch.float32)
    with torch.no_grad():
        means = window_distribution(model.policy, obs, flags, 2, burn_in).distribution.mean.numpy()
    expected = []
    for w in windows:
        state = None
        for i, step in enumerate(w):
            o = {"depth": data.depth[step], "state": norm.normalize_obs({"state": data.state[step]})["state"]}
            start = np.array([i == 0 or bool(starts[step])])
            out, state = model.predict(o, state=state, episode_start=start, deterministic=True)
            if i >= burn_in:
                expected.append(out)
    clipped = np.clip(means, -1.0, 1.0)
    np.testing.assert_allclose(clipped, np.array(expected), atol=1e-5)
    norm.close()


def test_lstm_imitation_saves_a_model_that_flies_with_its_state(tmp_path: Path) -> None:
    """BC of an LSTM memory-map policy in the hall: the held-out action error falls below half the
    untrained one, SB3Policy.load gives the RecurrentPPO model with the mapper, predict carries the LSTM
    state in its PolicyCarry (changing from step to step, back to a fresh episode's at an episode start),
    evaluation flies it, PPO refuses it, and an LSTM with a frame stack is refused."""
    path = imitate(
        imitate_cfg(tmp_path, name="bclstm", policy={**SMALL_NET, "lstm_hidden": 16, "memory_map": 48}, seq_len=16)
    )
    log = json.loads(path.with_name("imitation_log.json").read_text())
    assert log[0]["val_error"] < 0.5 * log[0]["untrained_val_error"]
    env = evaluation.make_env(EnvSpec(**HALL_ENV))
    policy = SB3Policy.load(path, env)
    assert is_recurrent(policy.model) and policy.mapper is not None
    obs, _ = env.reset(seed=1_000_000)
    first, carry = policy.predict(obs, None, np.array([True]))
    assert isinstance(carry, PolicyCarry) and carry.lstm is not None and carry.lstm[0].shape == (1, 1, 16)
    h0 = carry.lstm[0].copy()
    for _ in range(3):
        obs2, *_ = env.step(first)
        _, carry = policy.predict(obs2, carry, np.array([False]))
    assert not np.allclose(carry.lstm[0], h0)
    again, carry = policy.predict(obs, carry, np.array([True]))  # the same first frame of a new episode
    np.testing.assert_allclose(carry.lstm[0], h0, atol=1e-6)
    np.testing.assert_allclose(again, first, atol=1e-6)
    assert evaluation.evaluate(str(path), EnvSpec(**HALL_ENV), [1_000_000])[0].steps > 0
    env.close()
    with pytest.raises(ConfigError, match="lstm_hidden"):
        train(train_cfg(tmp_path, name="ppolstm", policy={**SMALL_NET, "lstm_hidden": 16}))
    with pytest.raises(ValueError, match="frame_stack"):
        PolicyNet(lstm_hidden=16, frame_stack=3)
