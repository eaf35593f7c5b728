"""A ``SubprocVecEnv`` whose first env steps in the calling process.

With SB3's ``SubprocVecEnv`` the main process sends the actions and then sleeps until every worker has
answered; on a 2-core machine the round trip (waking a process on the other core, ~0.25 ms) costs most
of a 0.3 ms ``Rooms-v0`` step. :class:`InlineSubprocVecEnv` keeps env 0 in the main process and steps
it *while* the workers step theirs, so one env's step hides the other's round trip. Results are the
same as ``SubprocVecEnv``'s for the same env functions and seeds: each env is stepped by the same code
(``DummyVecEnv`` in-process, ``SubprocVecEnv`` workers for the rest), only the schedule differs; env
0's reward passes ``DummyVecEnv``'s float32 buffer, so it is rounded to float32.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecEnv
from stable_baselines3.common.vec_env.base_vec_env import VecEnvIndices, VecEnvObs, VecEnvStepReturn


def _concat(parts: list[Any]) -> Any:
    """Concatenate batched observations (arrays, or dicts/tuples of arrays) along the env axis."""
    first = parts[0]
    if isinstance(first, dict):
        return {k: np.concatenate([p[k] for p in parts]) for k in first}
    if isinstance(first, tuple):
        return tuple(np.concatenate([p[i] for p in parts]) for i in range(len(first)))
    return np.concatenate(parts)


class InlineSubprocVecEnv(VecEnv):
    """``env_fns[0]`` in this process (stepped while the others step), ``env_fns[1:]`` in subprocesses."""

    def __init__(self, env_fns: list[Callable[[], gym.Env]], start_method: str | None = None) -> None:
        if len(env_fns) < 2:
            raise ValueError(f"InlineSubprocVecEnv needs at least 2 envs (1 inline + workers), got {len(env_fns)}")
        self.inline = DummyVecEnv(env_fns[:1])
        self.workers = SubprocVecEnv(env_fns[1:], start_method=start_method)
        super().__init__(len(env_fns), self.inline.observation_space, self.inline.action_space)
        self._actions: np.ndarray | None = None

    def _parts(self, indices: VecEnvIndices) -> tuple[list[int], list[int], list[int]]:
        """The positions of ``indices`` in the output, and the inline and worker indices among them."""
        idx = list(self._get_indices(indices))
        inline = [i for i in idx if i == 0]
        workers = [i - 1 for i in idx if i > 0]
        return idx, inline, workers

    def _merge(self, indices: VecEnvIndices, call: Callable[[VecEnv, list[int]], list[Any]]) -> list[Any]:
        idx, inline, workers = self._parts(indices)
        out = {0: call(self.inline, inline)[0]} if inline else {}
        for i, value in zip(workers, call(self.workers, workers) if workers else []):
            out[i + 1] = value
        return [out[i] for i in idx]

    def reset(self) -> VecEnvObs:
        for child, part in ((self.inline, slice(0, 1)), (self.workers, slice(1, None))):
            child._seeds = self._seeds[part]  # seeds and options set on this VecEnv reach its parts
            child._options = self._options[part]
        obs = _concat([self.inline.reset(), self.workers.reset()])
        self.reset_infos = list(self.inline.reset_infos) + list(self.workers.reset_infos)
        self._reset_seeds()
        self._reset_options()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions)
        self.workers.step_async(self._actions[1:])

    def step_wait(self) -> VecEnvStepReturn:
        assert self._actions is not None, "step_async must come first"
        self.inline.step_async(self._actions[:1])
        obs0, rew0, done0, info0 = self.inline.step_wait()  # runs while the workers step
        obs1, rew1, done1, info1 = self.workers.step_wait()
        self._actions = None
        infos = list(info0) + list(info1)
        return _concat([obs0, obs1]), np.concatenate([rew0, rew1]), np.concatenate([done0, done1]), infos

    def close(self) -> None:
        self.inline.close()
        self.workers.close()

    def get_images(self) -> Sequence[np.ndarray | None]:
        return list(self.inline.get_images()) + list(self.workers.get_images())

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        return self._merge(indices, lambda child, ids: child.get_attr(attr_name, ids))

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        self._merge(indices, lambda child, ids: [child.set_attr(attr_name, value, ids)] * len(ids))

    def env_method(
        self, method_name: str, *method_args: Any, indices: VecEnvIndices = None, **method_kwargs: Any
    ) -> list[Any]:
        return self._merge(
            indices, lambda child, ids: child.env_method(method_name, *method_args, indices=ids, **method_kwargs)
        )

    def env_is_wrapped(self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None) -> list[bool]:
        return self._merge(indices, lambda child, ids: child.env_is_wrapped(wrapper_class, ids))
