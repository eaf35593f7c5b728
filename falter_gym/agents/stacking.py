"""Frame stacking for memoryless policies: the last ``k`` observations as one, in the layout of SB3's
``VecFrameStack`` (depth frames along the channel axis, state vectors concatenated, the newest last,
zeros before the episode's first observation).

The env and the expert are unchanged: a stacked policy keeps its stack itself, in the recurrent
``state`` of ``predict`` (:class:`falter_gym.agents.policies.SB3Policy`), and imitation builds stacks
from the recorded episodes (:func:`stack_dataset`). The ``state`` vector is normalised before it is
stacked, so one ``VecNormalize`` of the plain observation serves a stacked policy too.
"""

from __future__ import annotations

import numpy as np
from gymnasium import spaces


def stacked_space(space: spaces.Dict, k: int) -> spaces.Dict:
    """The observation space of ``k`` stacked observations: depth ``(k*C, H, W)``, state ``(k*n,)``."""
    depth, state = space["depth"], space["state"]
    return spaces.Dict(
        {
            "depth": spaces.Box(np.concatenate([depth.low] * k), np.concatenate([depth.high] * k), dtype=depth.dtype),
            "state": spaces.Box(np.concatenate([state.low] * k), np.concatenate([state.high] * k), dtype=state.dtype),
        }
    )


def stack_factor(model_space: spaces.Dict, env_space: spaces.Dict) -> int | None:
    """``k`` if ``model_space`` is ``k`` stacked ``env_space`` observations (1: the same space), else None."""
    try:
        cm, ce = model_space["depth"].shape[0], env_space["depth"].shape[0]
    except (KeyError, IndexError, TypeError):
        return None
    if ce <= 0 or cm % ce:
        return None
    k = cm // ce
    return k if model_space == stacked_space(env_space, k) else None


class FrameStack:
    """Stacks of the last ``k`` observations for a batch of ``n`` envs."""

    def __init__(self, k: int, n: int, depth_shape: tuple[int, ...], state_size: int) -> None:
        self.k, self.c, self.m = k, depth_shape[0], state_size
        self.depth = np.zeros((n, k * depth_shape[0], *depth_shape[1:]), np.uint8)
        self.state = np.zeros((n, k * state_size), np.float32)

    def push(self, depth: np.ndarray, state: np.ndarray, episode_start: np.ndarray) -> dict[str, np.ndarray]:
        """Add one observation per env (``depth (n, C, H, W)``, ``state (n, m)``); envs whose episode
        starts now are cleared first. Returns copies of the stacks."""
        start = np.asarray(episode_start, bool).reshape(-1)
        self.depth[start] = 0
        self.state[start] = 0.0
        self.depth = np.roll(self.depth, -self.c, axis=1)
        self.state = np.roll(self.state, -self.m, axis=1)
        self.depth[:, -self.c :] = depth
        self.state[:, -self.m :] = state
        return {"depth": self.depth.copy(), "state": self.state.copy()}


def stack_dataset(
    depth: np.ndarray, state: np.ndarray, episode: np.ndarray, idx: np.ndarray, k: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Stacks for samples ``idx`` of recorded episodes (steps of an episode consecutive, ``episode`` its
    id per step): the ``k`` steps up to each sample, zeros before its episode's first step. Returns
    depth ``(n, k*C, H, W)``, state ``(n, k*m)`` and which slots hold a step, ``(n, k)`` bool."""
    idx = np.asarray(idx)
    n, c, m = len(idx), depth.shape[1], state.shape[1]
    out_d = np.zeros((n, k * c, *depth.shape[2:]), depth.dtype)
    out_s = np.zeros((n, k * m), state.dtype)
    valid = np.zeros((n, k), bool)
    for j in range(k):  # j steps back fills slot k - 1 - j
        back = idx - j
        ok = back >= 0
        ok[ok] = episode[back[ok]] == episode[idx[ok]]
        slot = k - 1 - j
        out_d[ok, slot * c : (slot + 1) * c] = depth[back[ok]]
        out_s[ok, slot * m : (slot + 1) * m] = state[back[ok]]
        valid[:, slot] = ok
    return out_d, out_s, valid
