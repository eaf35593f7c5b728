"""Two ``SubprocVecEnv`` variants for a machine with few cores, where the IPC round trip is the cost.

:class:`InlineSubprocVecEnv`: a ``SubprocVecEnv`` whose first env steps in the calling process.

With SB3's ``SubprocVecEnv`` the main process sends the actions and then sleeps until every worker has
answered; on a 2-core machine the round trip (waking a process on the other core, ~0.25 ms) costs most
of a 0.3 ms ``Rooms-v0`` step. :class:`InlineSubprocVecEnv` keeps env 0 in the main process and steps
it *while* the workers step theirs, so one env's step hides the other's round trip. Results are the
same as ``SubprocVecEnv``'s for the same env functions and seeds: each env is stepped by the same code
(``DummyVecEnv`` in-process, ``SubprocVecEnv`` workers for the rest), only the schedule differs; env
0's reward passes ``DummyVecEnv``'s float32 buffer, so it is rounded to float32.

:class:`GroupedSubprocVecEnv`: ``n_envs`` envs in ``n_workers`` processes, each stepping its share of the
envs one after another in a ``DummyVecEnv``: one round trip per worker and step carries several env
steps, so the round trip's cost is shared by them. Each env is stepped by ``DummyVecEnv`` (auto-reset,
``terminal_observation``, ``TimeLimit.truncated`` as SB3 sets them); results equal a ``DummyVecEnv`` of
the same env functions, with rewards in float32 like its buffer.
"""

from __future__ import annotations

import multiprocessing as mp
from collections.abc import Callable, Sequence
from multiprocessing.connection import Connection
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecEnv
from stable_baselines3.common.vec_env.base_vec_env import (
    CloudpickleWrapper,
    VecEnvIndices,
    VecEnvObs,
    VecEnvStepReturn,
)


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


def _group_worker(remote: Connection, parent_remote: Connection, env_fns: CloudpickleWrapper) -> None:
    """A :class:`GroupedSubprocVecEnv` worker: a ``DummyVecEnv`` of its env functions, driven by
    ``(command, data)`` messages: ``step`` (actions), ``reset`` (seeds, options), ``spaces``, ``call`` (a
    ``DummyVecEnv`` method name, args, kwargs) and ``close``."""
    parent_remote.close()
    venv = DummyVecEnv(env_fns.var)
    try:
        while True:
            cmd, data = remote.recv()
            if cmd == "step":
                remote.send(venv.step(data))
            elif cmd == "reset":
                venv._seeds, venv._options = data
                obs = venv.reset()
                remote.send((obs, venv.reset_infos))
            elif cmd == "spaces":
                remote.send((venv.observation_space, venv.action_space))
            elif cmd == "call":
                name, args, kwargs = data
                remote.send(getattr(venv, name)(*args, **kwargs))
            elif cmd == "close":
                venv.close()
                remote.close()
                break
            else:
                raise NotImplementedError(f"GroupedSubprocVecEnv worker: unknown command {cmd!r}")
    except (EOFError, KeyboardInterrupt):
        pass


class GroupedSubprocVecEnv(VecEnv):
    """``env_fns`` split into ``n_workers`` contiguous groups, each group a ``DummyVecEnv`` in one process."""

    def __init__(
        self, env_fns: list[Callable[[], gym.Env]], n_workers: int = 2, start_method: str | None = None
    ) -> None:
        n = len(env_fns)
        if not 1 <= n_workers <= n:
            raise ValueError(
                f"GroupedSubprocVecEnv: n_workers must be in 1..{n} (one env at least per worker), got {n_workers}"
            )
        if start_method is None:
            start_method = "forkserver" if "forkserver" in mp.get_all_start_methods() else "spawn"
        ctx = mp.get_context(start_method)
        bounds = np.linspace(0, n, n_workers + 1).round().astype(int)
        self.groups = [list(range(a, b)) for a, b in zip(bounds[:-1], bounds[1:])]
        self.remotes: list[Connection] = []
        self.processes = []
        for group in self.groups:
            remote, work_remote = ctx.Pipe()
            fns = CloudpickleWrapper([env_fns[i] for i in group])
            process = ctx.Process(target=_group_worker, args=(work_remote, remote, fns), daemon=True)
            process.start()
            work_remote.close()
            self.remotes.append(remote)
            self.processes.append(process)
        self.remotes[0].send(("spaces", None))
        observation_space, action_space = self.remotes[0].recv()
        super().__init__(n, observation_space, action_space)
        self.closed = False

    def _call(self, name: str, indices: VecEnvIndices, *args: Any, **kwargs: Any) -> list[Any]:
        """``DummyVecEnv.<name>(*args, indices=<local>, **kwargs)`` on the workers holding ``indices``,
        results in the order of ``indices``."""
        idx = list(self._get_indices(indices))
        asked = []
        for w, group in enumerate(self.groups):
            local = [group.index(i) for i in idx if i in group]
            if local:
                self.remotes[w].send(("call", (name, args, {**kwargs, "indices": local})))
                asked.append((w, local))
        out: dict[int, Any] = {}
        for w, local in asked:
            values = self.remotes[w].recv()
            for j, value in zip(local, [None] * len(local) if values is None else values):  # set_attr: None
                out[self.groups[w][j]] = value
        return [out[i] for i in idx]

    def reset(self) -> VecEnvObs:
        for remote, group in zip(self.remotes, self.groups):
            remote.send(("reset", ([self._seeds[i] for i in group], [self._options[i] for i in group])))
        replies = [remote.recv() for remote in self.remotes]
        self.reset_infos = [info for _, infos in replies for info in infos]
        self._reset_seeds()
        self._reset_options()
        return _concat([obs for obs, _ in replies])

    def step_async(self, actions: np.ndarray) -> None:
        actions = np.asarray(actions)
        for remote, group in zip(self.remotes, self.groups):
            remote.send(("step", actions[group[0] : group[-1] + 1]))

    def step_wait(self) -> VecEnvStepReturn:
        replies = [remote.recv() for remote in self.remotes]
        obs, rewards, dones, infos = zip(*replies)
        return _concat(list(obs)), np.concatenate(rewards), np.concatenate(dones), [i for part in infos for i in part]

    def close(self) -> None:
        if self.closed:
            return
        for remote in self.remotes:
            remote.send(("close", None))
        for process in self.processes:
            process.join()
        self.closed = True

    def get_images(self) -> Sequence[np.ndarray | None]:
        for remote in self.remotes:
            remote.send(("call", ("get_images", (), {})))
        return [image for remote in self.remotes for image in remote.recv()]

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        return self._call("get_attr", indices, attr_name)

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        self._call("set_attr", indices, attr_name, value)

    def env_method(
        self, method_name: str, *method_args: Any, indices: VecEnvIndices = None, **method_kwargs: Any
    ) -> list[Any]:
        return self._call("env_method", indices, method_name, *method_args, **method_kwargs)

    def env_is_wrapped(self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None) -> list[bool]:
        return self._call("env_is_wrapped", indices, wrapper_class)
