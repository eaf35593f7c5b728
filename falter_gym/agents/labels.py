"""The expert's action for every observation an env returns, in its ``info``: DAgger's relabelling of the
learner's states, for RL training (``anchor.online_expert``, :class:`falter_gym.agents.anchor.ExpertAnchor`).

:class:`ExpertLabels` runs a :class:`falter_gym.baselines.FalterExpert` alongside the policy that flies the
env, on the same observations, as ``falter imitate``'s DAgger rounds do: a fresh expert memory at each
reset (with the episode's known floor map), one planner frame per observation, its set-points clipped to
the action space, under ``info[EXPERT_ACTION]``. The reset's info labels the first observation, each
step's info the observation that step returns; a step that ends the episode is not labelled (its
observation is never acted on). The env, its observation and its rewards are unchanged.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from falter_gym.baselines import FalterExpert
from falter_gym.baselines.expert import ExpertMemory

#: The ``info`` key of the expert's action ``(4,) float32`` in [-1, 1].
EXPERT_ACTION = "expert_action"


class ExpertLabels(gym.Wrapper):
    """Adds the expert's action for the returned observation to ``info`` (module docstring); ``preset``:
    the expert preset (configs/expert) or YAML path."""

    def __init__(self, env: gym.Env, preset: str) -> None:
        super().__init__(env)
        self.expert = FalterExpert.from_env(env, preset)
        self._memory: ExpertMemory | None = None

    def _label(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        assert self._memory is not None
        action = self.expert.plan(obs["depth"], obs["state"], self._memory).action
        return np.clip(np.asarray(action, np.float32), -1.0, 1.0)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[dict, dict]:
        obs, info = self.env.reset(seed=seed, options=options)
        self._memory = self.expert.new_memory(0)
        return obs, {**info, EXPERT_ACTION: self._label(obs)}

    def step(self, action: Any) -> tuple[dict, float, bool, bool, dict]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        if not (terminated or truncated):
            info = {**info, EXPERT_ACTION: self._label(obs)}
        return obs, reward, terminated, truncated, info
