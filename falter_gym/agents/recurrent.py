"""Imitation of a recurrent policy: sb3_contrib's ``RecurrentPPO`` (``MultiInputLstmPolicy``: the same CNN
and state features as the feed-forward policy, then an LSTM before the actor head) fitted by BC on
windows of consecutive steps of the dataset's episodes.

Meant for the expert's in-place decisions, which depend on what it committed to frames ago (the height
band it climbs into, how long it has braked) and which neither one frame nor the memory image shows.
Measured (README, "Session 25"): it fits the expert's labels better and flies worse.
A window is ``burn_in`` steps that only warm the LSTM's state (no gradient, as R2D2's burn-in) and then
``seq_len`` steps whose actions are fitted; the state starts at zero at the window's start and is reset
where an episode starts inside it, as when the policy flies (it starts each episode at zero).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from stable_baselines3.common.base_class import BaseAlgorithm


def is_recurrent(model: BaseAlgorithm) -> bool:
    """Whether ``model``'s policy carries an LSTM state (sb3_contrib's recurrent policies)."""
    return hasattr(model.policy, "lstm_actor")


def episode_starts(episode: np.ndarray) -> np.ndarray:
    """``(N,) bool``: True at each dataset step that begins an episode (the first step, and wherever the
    ``episode`` id changes from the step before)."""
    episode = np.asarray(episode)
    starts = np.ones(len(episode), bool)
    starts[1:] = episode[1:] != episode[:-1]
    return starts


def sequence_windows(n: int, seq_len: int, burn_in: int, rng: np.random.Generator) -> np.ndarray:
    """``(W, burn_in + seq_len)`` dataset indices of one epoch's windows, in random order: the fitted parts
    tile ``[burn_in + o, n)`` in blocks of ``seq_len`` from a random offset ``o`` in ``[0, seq_len)``, each
    preceded by its ``burn_in`` steps, so every step from ``burn_in + seq_len`` on is fitted once an epoch
    (the tail shorter than a block is left out). Empty when ``n`` holds no whole window."""
    if seq_len < 1 or burn_in < 0:
        raise ValueError(f"seq_len {seq_len} (allowed >= 1), burn_in {burn_in} (allowed >= 0)")
    offset = int(rng.integers(seq_len))
    first = np.arange(burn_in + offset, n - seq_len + 1, seq_len)
    windows = first[:, None] - burn_in + np.arange(burn_in + seq_len)[None, :]
    return windows[rng.permutation(len(windows))]


def zero_state(policy: Any, n_seq: int) -> tuple[torch.Tensor, torch.Tensor]:
    """The LSTM's (hidden, cell) state of ``n_seq`` sequences at an episode's start."""
    layers, _, hidden = policy.lstm_hidden_state_shape
    zeros = torch.zeros(layers, n_seq, hidden, device=policy.device)
    return zeros, zeros.clone()


def _flat(x: dict[str, torch.Tensor], part: slice, n_seq: int, length: int) -> dict[str, torch.Tensor]:
    """Steps ``part`` of each of ``n_seq`` sequences of ``length`` laid out sequence-major, as sequence-major."""
    out = {}
    for key, v in x.items():
        v = v.reshape(n_seq, length, *v.shape[1:])[:, part]
        out[key] = v.reshape(-1, *v.shape[2:])
    return out


def window_distribution(
    policy: Any, obs: dict[str, torch.Tensor], starts: torch.Tensor, n_seq: int, burn_in: int
) -> Any:
    """The action distribution of the fitted steps of ``n_seq`` windows of ``burn_in`` + fitted steps
    (``obs`` and ``starts`` flattened sequence-major, as sb3_contrib lays out sequences): the burn-in
    runs without gradient from a zero state, the fitted steps from the state it leaves."""
    length = len(starts) // n_seq
    state = zero_state(policy, n_seq)
    if burn_in:
        warm = slice(0, burn_in)
        with torch.no_grad():
            _, state = policy.get_distribution(
                _flat(obs, warm, n_seq, length), state, starts.reshape(n_seq, length)[:, warm].reshape(-1)
            )
    fit = slice(burn_in, length)
    dist, _ = policy.get_distribution(
        _flat(obs, fit, n_seq, length), state, starts.reshape(n_seq, length)[:, fit].reshape(-1)
    )
    return dist


def sequential_actions(policy: Any, chunks: Any, n_steps: int) -> np.ndarray:
    """Deterministic actions ``(n_steps, A)`` of the policy flying one long sequence, fed in ``chunks``:
    an iterable of ``(obs, starts)`` tensors, consecutive, the LSTM state carried from chunk to chunk
    and reset where ``starts`` is 1 (the policy's own layout: as ``SB3Policy`` flies it)."""
    state = zero_state(policy, 1)
    out = []
    with torch.no_grad():
        for obs, starts in chunks:
            dist, state = policy.get_distribution(obs, state, starts)
            out.append(dist.get_actions(deterministic=True).cpu().numpy())
    actions = np.concatenate(out) if out else np.zeros((0,), np.float32)
    if len(actions) != n_steps:
        raise ValueError(f"sequential_actions: got {len(actions)} actions for {n_steps} steps")
    return actions
