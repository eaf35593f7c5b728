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
envs one after another: one round trip per worker and step carries several env steps, so the round
trip's cost is shared by them. Each env is stepped by ``DummyVecEnv``'s rules (auto-reset,
``terminal_observation``, ``TimeLimit.truncated`` as SB3 sets them); results equal a ``DummyVecEnv`` of
the same env functions, with rewards in float32 like its buffer. Observations, rewards and dones travel
through one shared-memory block that every process writes its group's rows into (no observation is
pickled or concatenated); the pipes carry the actions, the info dicts and the commands. With ``inline=True`` the first group
steps in the calling process (sent to last, so it steps while the workers step theirs); with ``spin_s``
both sides poll the pipe for that long before sleeping in ``recv``, which on a small VM saves the late
wake-up of a sleeping process (``vec_env: spin`` in training configs: both, one process per core).
"""

from __future__ import annotations

import multiprocessing as mp
import time
from collections.abc import Callable, Sequence
from multiprocessing import shared_memory
from multiprocessing.connection import Connection
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecEnv
from stable_baselines3.common.vec_env.base_vec_env import (
    CloudpickleWrapper,
    VecEnvIndices,
    VecEnvObs,
    VecEnvStepReturn,
)
from stable_baselines3.common.vec_env.util import dict_to_obs, obs_space_info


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


def _recv(conn: Connection, spin_s: float, idle: Callable[[], bool] | None = None) -> Any:
    """``conn.recv()``, after polling the pipe (busy, without sleeping) for up to ``spin_s`` [s].

    A process asleep in ``recv`` is woken by the kernel when the message arrives, which on a small VM
    takes about as long as a ``Rooms-v0`` step; a process that polls sees it at once. Polling burns the
    core it runs on, so it pays only while every process has a core of its own.

    ``idle``: one short step of work to do while nothing has arrived (True while work remains), run
    between polls before the spinning starts; the message waits at most one such step."""
    if idle is not None:
        while not conn.poll() and idle():
            pass
    if spin_s > 0.0 and not conn.poll():
        deadline = time.perf_counter() + spin_s
        while not conn.poll() and time.perf_counter() < deadline:
            pass
    return conn.recv()


class _SharedBuffers:
    """The observations, rewards (float32, like ``DummyVecEnv``'s buffer) and dones of all ``n_envs`` envs
    in one shared-memory block, which every process of a :class:`GroupedSubprocVecEnv` maps: each
    process writes its group's rows in place, so no observation is pickled or concatenated. ``name``:
    attach to the block that ``name`` names (in a worker), else create one (the owner unlinks it)."""

    def __init__(self, observation_space: spaces.Space, n_envs: int, name: str | None = None) -> None:
        keys, shapes, dtypes = obs_space_info(observation_space)
        layout: list[tuple[Any, tuple[int, ...], np.dtype, int]] = []
        size = 0
        for key in keys:
            layout.append((key, (n_envs, *shapes[key]), np.dtype(dtypes[key]), size))
            size += _aligned(n_envs * int(np.prod(shapes[key], dtype=np.int64)) * np.dtype(dtypes[key]).itemsize)
        rewards_at, dones_at = size, size + _aligned(4 * n_envs)
        size = dones_at + _aligned(n_envs)
        self.observation_space = observation_space
        self.owner = name is None
        self.shm = shared_memory.SharedMemory(name=name, create=self.owner, size=size if self.owner else 0)
        buf = self.shm.buf
        self.obs = {key: np.ndarray(shape, dtype, buffer=buf, offset=at) for key, shape, dtype, at in layout}
        self.rewards = np.ndarray((n_envs,), np.float32, buffer=buf, offset=rewards_at)
        self.dones = np.ndarray((n_envs,), np.bool_, buffer=buf, offset=dones_at)

    def put(self, i: int, obs: Any) -> None:
        """Env ``i``'s observation into its rows (a dict, a tuple or an array, as the space says)."""
        if isinstance(self.observation_space, (spaces.Dict, spaces.Tuple)):
            for key, rows in self.obs.items():
                rows[i] = obs[key]
        else:
            self.obs[None][i] = obs

    def observations(self) -> VecEnvObs:
        """A copy of all envs' observations (the buffers change at the next step)."""
        return dict_to_obs(self.observation_space, {key: rows.copy() for key, rows in self.obs.items()})

    def close(self) -> None:
        self.obs, self.rewards, self.dones = {}, np.empty(0, np.float32), np.empty(0, np.bool_)  # drop the views
        self.shm.close()
        if self.owner:
            self.shm.unlink()


def _aligned(n_bytes: int, to: int = 64) -> int:
    return -(-n_bytes // to) * to


def _preparer(env: gym.Env) -> Callable[[], bool] | None:
    """The outermost ``prepare_world_step`` of ``env`` and its wrappers (a wrapper that sets the reset seeds,
    as ``falter_gym.agents.envs.SplitSeeds``, prepares for them), or None."""
    try:
        return env.get_wrapper_attr("prepare_world_step")
    except AttributeError:
        return None


class _Group:
    """One process's share of a :class:`GroupedSubprocVecEnv`: envs ``first .. first + len - 1``, stepped
    one after another by SB3's ``DummyVecEnv`` rules (auto-reset, ``terminal_observation``,
    ``TimeLimit.truncated``), their observations, rewards and dones written into the shared buffers.
    A ``DummyVecEnv`` of the envs answers the attribute and method calls.

    With ``prepare_worlds``, :meth:`idle_step` prepares, a short step at a time, the world each env's
    next auto-reset will generate (envs with a ``prepare_world_step`` method, as ``FalterEnv``, or a
    wrapper with one), so the reset in a later ``step`` only builds it: the process does it while it
    waits for a command."""

    def __init__(self, env_fns: list[Callable[[], gym.Env]], first: int, prepare_worlds: bool = False) -> None:
        self.venv = DummyVecEnv(env_fns)
        self.first = first
        self.buffers: _SharedBuffers | None = None
        self._preparers = [_preparer(env) if prepare_worlds else None for env in self.venv.envs]
        self._unprepared: list[int] = []  # envs whose next world may still need steps, in order

    def _needs_world(self, j: int) -> None:
        if self._preparers[j] is not None and j not in self._unprepared:
            self._unprepared.append(j)

    def idle_step(self) -> bool:
        """One short step of preparing an env's next world; False when every env's is ready."""
        while self._unprepared:
            prepare = self._preparers[self._unprepared[0]]
            assert prepare is not None
            if prepare():
                return True
            self._unprepared.pop(0)
        return False

    def serve(self, cmd: str, data: Any) -> Any:
        """The reply to one ``(command, data)`` message: ``step`` (actions; replies the infos and the
        auto-resets' reset infos), ``reset`` (seeds, options; replies the reset infos), ``attach`` (the
        shared block's name and size), ``spaces``, or ``call`` (a ``DummyVecEnv`` method, args, kwargs)."""
        if cmd == "step":
            return self._step(data)
        if cmd == "reset":
            return self._reset(*data)
        if cmd == "attach":
            name, n_envs = data
            self.buffers = _SharedBuffers(self.venv.observation_space, n_envs, name)
            return None
        if cmd == "spaces":
            return self.venv.observation_space, self.venv.action_space
        if cmd == "call":
            name, args, kwargs = data
            return getattr(self.venv, name)(*args, **kwargs)
        raise NotImplementedError(f"GroupedSubprocVecEnv worker: unknown command {cmd!r}")

    def _step(self, actions: np.ndarray) -> tuple[list[dict], dict[int, dict]]:
        buffers = self.buffers
        assert buffers is not None, "attach comes first"
        infos: list[dict] = []
        reset_infos: dict[int, dict] = {}
        for j, env in enumerate(self.venv.envs):
            i = self.first + j
            obs, reward, terminated, truncated, info = env.step(actions[j])
            done = terminated or truncated
            info["TimeLimit.truncated"] = truncated and not terminated
            if done:
                info["terminal_observation"] = obs
                obs, reset_infos[j] = env.reset()
                self._needs_world(j)
            buffers.put(i, obs)
            buffers.rewards[i] = reward
            buffers.dones[i] = done
            infos.append(info)
        return infos, reset_infos

    def _reset(self, seeds: list[int | None], options: list[dict]) -> list[dict]:
        buffers = self.buffers
        assert buffers is not None, "attach comes first"
        reset_infos = []
        for j, env in enumerate(self.venv.envs):
            obs, info = env.reset(seed=seeds[j], **({"options": options[j]} if options[j] else {}))
            buffers.put(self.first + j, obs)
            reset_infos.append(info)
            self._needs_world(j)
        return reset_infos

    def close(self) -> None:
        self.venv.close()
        if self.buffers is not None:
            self.buffers.close()


def _group_worker(
    remote: Connection,
    parent_remote: Connection,
    env_fns: CloudpickleWrapper,
    first: int,
    spin_s: float = 0.0,
    prepare_worlds: bool = False,
) -> None:
    """A :class:`GroupedSubprocVecEnv` worker: a :class:`_Group` of its env functions, answering
    messages until ``close`` (preparing its envs' next worlds while it waits for one)."""
    parent_remote.close()
    group = _Group(env_fns.var, first, prepare_worlds)
    try:
        while True:
            cmd, data = _recv(remote, spin_s, group.idle_step)
            if cmd == "close":
                group.close()
                remote.close()
                break
            remote.send(group.serve(cmd, data))
    except (EOFError, KeyboardInterrupt):
        pass


class _InProcessGroup:
    """A group stepped by the calling process, behind a worker pipe's ``send``/``recv``: ``send`` runs the
    command at once (so a group sent to last steps while the workers step theirs), ``recv`` returns its reply."""

    def __init__(self, env_fns: list[Callable[[], gym.Env]], first: int, prepare_worlds: bool = False) -> None:
        self.group = _Group(env_fns, first, prepare_worlds)
        self._reply: Any = None

    def send(self, message: tuple[str, Any]) -> None:
        cmd, data = message
        if cmd == "close":
            self.group.close()
        else:
            self._reply = self.group.serve(cmd, data)

    def recv(self) -> Any:
        reply, self._reply = self._reply, None
        return reply


class GroupedSubprocVecEnv(VecEnv):
    """``env_fns`` split into ``n_workers`` contiguous groups, each group's envs stepped in one process by
    ``DummyVecEnv``'s rules, writing into one shared-memory block of all observations (:class:`_SharedBuffers`).

    ``inline=True``: the first group is stepped by the calling process itself, after the other groups'
    actions are sent, so ``n_workers`` processes include this one (2 workers on 2 cores: this process
    and one subprocess). ``spin_s`` > 0: both sides poll the pipe for up to ``spin_s`` [s] before they
    sleep in ``recv`` (see :func:`_recv`); use it only when no process shares a core with another.
    ``prepare_worlds`` (default): every process, while it waits (a worker for its next command, this
    process for the workers' replies), generates a short step at a time the world of each of its envs'
    next auto-reset (``FalterEnv.prepare_world_step``); results do not change, only when the work is
    done. Worth it while each process has a core of its own; with more processes than cores, the
    waiting ones would take CPU from the others."""

    def __init__(
        self,
        env_fns: list[Callable[[], gym.Env]],
        n_workers: int = 2,
        start_method: str | None = None,
        inline: bool = False,
        spin_s: float = 0.0,
        prepare_worlds: bool = True,
    ) -> None:
        n = len(env_fns)
        if not 1 <= n_workers <= n:
            raise ValueError(
                f"GroupedSubprocVecEnv: n_workers must be in 1..{n} (one env at least per worker), got {n_workers}"
            )
        if not 0.0 <= spin_s <= 1.0:
            raise ValueError(f"GroupedSubprocVecEnv: spin_s must be in [0, 1] s, got {spin_s}")
        if start_method is None:
            start_method = "forkserver" if "forkserver" in mp.get_all_start_methods() else "spawn"
        ctx = mp.get_context(start_method)
        bounds = np.linspace(0, n, n_workers + 1).round().astype(int)
        self.groups = [list(range(a, b)) for a, b in zip(bounds[:-1], bounds[1:])]
        self.spin_s = spin_s
        self.remotes: list[Connection | _InProcessGroup] = []
        self.processes = []
        for w, group in enumerate(self.groups):
            if inline and w == 0:
                self.remotes.append(_InProcessGroup([env_fns[i] for i in group], group[0], prepare_worlds))
                continue
            remote, work_remote = ctx.Pipe()
            fns = CloudpickleWrapper([env_fns[i] for i in group])
            process = ctx.Process(
                target=_group_worker, args=(work_remote, remote, fns, group[0], spin_s, prepare_worlds), daemon=True
            )
            process.start()
            work_remote.close()
            self.remotes.append(remote)
            self.processes.append(process)
        # Messages go to the subprocesses first and to the in-process group last (it runs on send).
        self._order = sorted(range(len(self.groups)), key=lambda w: isinstance(self.remotes[w], _InProcessGroup))
        inline_group = self.remotes[0] if inline else None
        self._idle = inline_group.group.idle_step if isinstance(inline_group, _InProcessGroup) else None
        self._send(lambda w: ("spaces", None), [0])
        observation_space, action_space = self._recv(0)
        super().__init__(n, observation_space, action_space)
        self.buffers = _SharedBuffers(observation_space, n)
        self._send(lambda w: ("attach", (self.buffers.shm.name, n)))
        for w in range(len(self.groups)):
            self._recv(w)
        self.closed = False

    def _send(self, message: Callable[[int], tuple[str, Any]], workers: Sequence[int] | None = None) -> None:
        """``message(w)`` to each of ``workers`` (all by default), the in-process group last."""
        for w in self._order:
            if workers is None or w in workers:
                self.remotes[w].send(message(w))

    def _recv(self, w: int) -> Any:
        remote = self.remotes[w]
        return remote.recv() if isinstance(remote, _InProcessGroup) else _recv(remote, self.spin_s, self._idle)

    def _call(self, name: str, indices: VecEnvIndices, *args: Any, **kwargs: Any) -> list[Any]:
        """``DummyVecEnv.<name>(*args, indices=<local>, **kwargs)`` on the groups holding ``indices``,
        results in the order of ``indices``."""
        idx = list(self._get_indices(indices))
        local = {w: [group.index(i) for i in idx if i in group] for w, group in enumerate(self.groups)}
        asked = [w for w in range(len(self.groups)) if local[w]]
        self._send(lambda w: ("call", (name, args, {**kwargs, "indices": local[w]})), asked)
        out: dict[int, Any] = {}
        for w in asked:
            values = self._recv(w)
            for j, value in zip(local[w], [None] * len(local[w]) if values is None else values):  # set_attr: None
                out[self.groups[w][j]] = value
        return [out[i] for i in idx]

    def reset(self) -> VecEnvObs:
        self._send(
            lambda w: ("reset", ([self._seeds[i] for i in self.groups[w]], [self._options[i] for i in self.groups[w]]))
        )
        self.reset_infos = [info for w in range(len(self.groups)) for info in self._recv(w)]
        self._reset_seeds()
        self._reset_options()
        return self.buffers.observations()

    def step_async(self, actions: np.ndarray) -> None:
        actions = np.asarray(actions)
        self._send(lambda w: ("step", actions[self.groups[w][0] : self.groups[w][-1] + 1]))

    def step_wait(self) -> VecEnvStepReturn:
        infos: list[dict] = []
        for w, group in enumerate(self.groups):
            group_infos, reset_infos = self._recv(w)
            infos += group_infos
            for j, info in reset_infos.items():
                self.reset_infos[group[j]] = info
        return self.buffers.observations(), self.buffers.rewards.copy(), self.buffers.dones.copy(), infos

    def close(self) -> None:
        if self.closed:
            return
        self._send(lambda w: ("close", None))
        for process in self.processes:
            process.join()
        self.buffers.close()
        self.closed = True

    def get_images(self) -> Sequence[np.ndarray | None]:
        self._send(lambda w: ("call", ("get_images", (), {})))
        return [image for w in range(len(self.groups)) for image in self._recv(w)]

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
