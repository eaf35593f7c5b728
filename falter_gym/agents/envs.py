"""Environments for training and evaluation: seed-split discipline (DESIGN.md) and SB3 VecEnvs."""

from __future__ import annotations

import json
import os
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecEnv

from falter_gym.agents.config import SPLIT_FIRST_SEED, SPLIT_SIZE, VEC_ENVS, EnvSpec, ReplayParams
from falter_gym.agents.labels import ExpertLabels
from falter_gym.agents.memory import MemoryMapObservation
from falter_gym.agents.vec_env import GroupedSubprocVecEnv, InlineSubprocVecEnv
from falter_gym.config import ConfigError, save_yaml


class SplitSeeds(gym.Wrapper):
    """Every ``reset()`` without a seed takes the next seed of an arithmetic sequence inside one split.

    Reset ``k`` uses ``first + k * stride`` (wrapping inside the split's 10^6 seeds), so training envs
    only ever see training worlds and evaluation envs only held-out ones. With ``cycle`` the sequence
    restarts after ``cycle`` resets, and :meth:`restart` starts it again (the same evaluation worlds
    every time). With ``replay`` seeds (of the same split) and ``replay_fraction`` > 0, reset ``k`` instead
    takes one of those, uniformly, with that probability: a draw of a generator seeded by ``(first, k)``,
    so the choice is reproducible and :meth:`next_seed` can announce it before the reset. An explicit
    ``reset(seed=s)`` is passed through unchanged.
    """

    def __init__(
        self,
        env: gym.Env,
        split: str,
        first: int,
        stride: int = 1,
        cycle: int | None = None,
        replay: Sequence[int] = (),
        replay_fraction: float = 0.0,
    ) -> None:
        super().__init__(env)
        if split not in SPLIT_FIRST_SEED:
            raise ValueError(f"split {split!r}: allowed values: {', '.join(SPLIT_FIRST_SEED)}")
        self.base, self.first, self.stride, self.cycle = SPLIT_FIRST_SEED[split], first, stride, cycle
        outside = [s for s in replay if not self.base <= s < self.base + SPLIT_SIZE]
        if outside:
            raise ValueError(
                f"replay seeds {outside[:3]} lie outside the {split} split [{self.base}, {self.base + SPLIT_SIZE})"
            )
        if not 0.0 <= replay_fraction <= 1.0:
            raise ValueError(f"replay_fraction {replay_fraction}: allowed values: 0 to 1")
        self.replay, self.replay_fraction = tuple(int(s) for s in replay), replay_fraction if replay else 0.0
        self.count = 0

    def next_seed(self) -> int:
        k = self.count % self.cycle if self.cycle else self.count
        if self.replay_fraction > 0.0:
            rng = np.random.default_rng((self.first, k))
            if rng.random() < self.replay_fraction:
                return self.replay[int(rng.integers(len(self.replay)))]
        return self.base + (self.first + k * self.stride) % SPLIT_SIZE

    def restart(self) -> None:
        self.count = 0

    def resets_done(self) -> int:
        """How many seedless resets this env has made: its place in the sequence (saved with each training
        checkpoint, ``falter_gym.agents.train.AtomicCheckpoint``)."""
        return self.count

    def continue_after(self, resets: int) -> None:
        """Go on with the sequence as if ``resets`` seedless resets had been made: a resumed run's envs fly
        new worlds instead of the first part's again."""
        if resets < 0:
            raise ValueError(f"resets {resets}: allowed values: >= 0")
        self.count = int(resets)

    def prepare_world_step(self) -> bool:
        """One step of preparing the world of the next reset, with the seed it will pass
        (``FalterEnv.prepare_world_step``); False when there is nothing (more) to prepare."""
        prepare = getattr(self.env.unwrapped, "prepare_world_step", None)
        return bool(prepare(seed=self.next_seed())) if prepare is not None else False

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> Any:
        if seed is None:
            seed = self.next_seed()
            self.count += 1
        return self.env.reset(seed=seed, options=options)


def make_env(spec: EnvSpec, render_mode: str | None = None) -> gym.Env:
    """``gym.make`` of the spec's id, preset and overrides."""
    return gym.make(
        spec.id,
        render_mode=render_mode,
        max_episode_steps=spec.max_episode_steps,
        config=spec.config,
        **dict(spec.overrides),
    )


def save_resolved_env(spec: EnvSpec, path: str | os.PathLike[str]) -> None:
    """The env config ``spec`` resolves to (its preset, the id's registered arguments and the overrides:
    the built env's own ``cfg``), as YAML at ``path``, atomically."""
    env = make_env(spec)
    try:
        save_yaml(env.unwrapped.cfg, path)
    finally:
        env.close()


def replay_seeds(params: ReplayParams, spec: EnvSpec) -> tuple[int, ...]:
    """The worlds ``params.episodes`` (a ``falter evaluate --split train --out`` file of ``spec``'s env id)
    records as unsuccessful, in its order; a file of another split or env, or with no failure, is refused."""
    path = Path(str(params.episodes))
    if not path.is_file():
        raise FileNotFoundError(f"replay.episodes {path} does not exist (write it with falter evaluate --out)")
    try:
        report = json.loads(path.read_text())
        split, env_id, episodes = report["split"], report["env"]["id"], report["episodes"]
        failed = tuple(int(e["seed"]) for e in episodes if not e["success"])
    except (ValueError, KeyError, TypeError) as err:
        raise ConfigError(f"replay.episodes {path}: not a falter evaluate --out file ({err})") from err
    if split != "train":
        raise ConfigError(
            f"replay.episodes {path}: episodes of the {split!r} split; allowed: 'train' (held-out worlds stay unseen)"
        )
    if env_id != spec.id or report["env"].get("config") != spec.config:
        raise ConfigError(
            f"replay.episodes {path}: episodes of {env_id} ({report['env'].get('config')}), allowed: this run's "
            f"env.id {spec.id} and env.config {spec.config}"
        )
    if spec.overrides:
        warnings.warn(
            f"replay.episodes {path} was evaluated without this run's env.overrides, which may change the worlds "
            "its seeds make",
            stacklevel=2,
        )
    if not failed:
        raise ConfigError(f"replay.episodes {path}: every episode succeeded; nothing to replay")
    return failed


def _factory(
    spec: EnvSpec,
    split: str,
    first: int,
    stride: int,
    cycle: int | None,
    memory_map: int,
    memory_trail: bool,
    replay: Sequence[int] = (),
    replay_fraction: float = 0.0,
    expert_labels: str | None = None,
) -> Any:
    def init() -> gym.Env:
        # The "module:id" form imports falter_gym (and so registers its envs) inside subprocess workers.
        env = gym.make(
            f"falter_gym:{spec.id}",
            max_episode_steps=spec.max_episode_steps,
            config=spec.config,
            **dict(spec.overrides),
        )
        if expert_labels is not None:
            env = ExpertLabels(env, expert_labels)
        if memory_map:
            env = MemoryMapObservation(env, memory_map, memory_trail)
        return SplitSeeds(Monitor(env), split, first, stride, cycle, replay, replay_fraction)

    return init


SPIN_S = 0.005
"""[s] how long ``vec_env: spin`` polls a pipe before sleeping: longer than a step plus a policy call."""


def make_vec_env(
    spec: EnvSpec,
    n_envs: int,
    split: str,
    first: int,
    vec_env: str = "dummy",
    cycle: int | None = None,
    memory_map: int = 0,
    memory_trail: bool = False,
    replay: Sequence[int] = (),
    replay_fraction: float = 0.0,
    expert_labels: str | None = None,
) -> VecEnv:
    """``n_envs`` Monitor-wrapped envs; env ``i`` resets through seeds ``first + i, first + i + n_envs, ...``
    of ``split`` (a ``replay_fraction`` of them replaced by ``replay`` seeds: :class:`SplitSeeds`). With
    ``memory_map`` > 0 each observation carries the memory image of that side [px]
    (:class:`falter_gym.agents.memory.MemoryMapObservation`), with the trail channel if ``memory_trail``.
    With ``expert_labels`` (an expert preset) each env's infos carry that expert's action for the returned
    observation (:class:`falter_gym.agents.labels.ExpertLabels`)."""
    fns = [
        _factory(
            spec, split, first + i, n_envs, cycle, memory_map, memory_trail, replay, replay_fraction, expert_labels
        )
        for i in range(n_envs)
    ]
    if vec_env not in VEC_ENVS:
        raise ValueError(f"vec_env {vec_env!r}: allowed values: {', '.join(VEC_ENVS)}")
    if vec_env == "subproc" and n_envs > 1:
        return SubprocVecEnv(fns, start_method="forkserver")
    if vec_env == "inline" and n_envs > 1:
        return InlineSubprocVecEnv(fns, start_method="forkserver")
    if vec_env in ("grouped", "spin") and n_envs > 1:
        workers = min(n_envs, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1)
        spin = vec_env == "spin" and workers > 1
        return GroupedSubprocVecEnv(
            fns, n_workers=workers, start_method="forkserver", inline=spin, spin_s=SPIN_S if spin else 0.0
        )
    return DummyVecEnv(fns)
