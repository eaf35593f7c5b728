"""One evaluation code path for every policy (expert, random, SB3 models): episodes on given seeds,
optionally spread over worker processes, each returning an :class:`EpisodeResult`."""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from typing import Any, TypeVar

import gymnasium as gym
import numpy as np
import torch

from falter_gym.agents.config import SPLIT_FIRST_SEED, EnvSpec
from falter_gym.agents.envs import make_env
from falter_gym.agents.metrics import EpisodeResult, surface_distance
from falter_gym.agents.policies import Policy, load_policy
from falter_gym.video import VideoWriter

T = TypeVar("T")


def split_seeds(split: str, episodes: int, offset: int = 0) -> list[int]:
    """The seeds of ``episodes`` consecutive episodes of ``split`` after skipping ``offset``."""
    if split not in SPLIT_FIRST_SEED:
        raise ValueError(f"split {split!r}: allowed values: {', '.join(SPLIT_FIRST_SEED)}")
    first = SPLIT_FIRST_SEED[split] + offset
    return list(range(first, first + episodes))


def run_episode(env: gym.Env, policy: Policy, seed: int, frames: list[np.ndarray] | None = None) -> EpisodeResult:
    """Fly one episode of ``policy`` from ``reset(seed=seed)``; append rendered frames to ``frames``."""
    if hasattr(policy, "seed"):
        policy.seed(seed)  # the random policy: the same actions for the same episode, in any worker
    obs, info = env.reset(seed=seed)
    base = env.unwrapped
    start_distance = float(info["route_remaining"])
    state, episode_start = None, np.array([True])
    terminated = truncated = False
    steps = 0
    while not (terminated or truncated):
        action, state = policy.predict(obs, state=state, episode_start=episode_start, deterministic=True)
        episode_start = np.array([False])
        obs, _, terminated, truncated, info = env.step(np.asarray(action, dtype=np.float32).reshape(-1))
        steps += 1
        if frames is not None:
            frames.append(env.render())
    trajectory = base.trajectory()
    clearance = surface_distance(trajectory, base.world.primitives).min() if len(trajectory) else math.inf
    return EpisodeResult(
        seed=seed,
        success=bool(info["is_success"]),
        collision=bool(info["collision"]),
        timeout=bool(truncated and not terminated),
        steps=steps,
        dt=1.0 / base.cfg.agent_hz,
        path_length=float(info["path_length"]),
        shortest_path_length=float(info["shortest_path_length"]),
        start_distance=start_distance,
        final_distance=float(info["route_remaining"]),
        min_clearance=float(clearance),
        trajectory=trajectory,
    )


def _worker(policy_spec: str, env_spec: EnvSpec, policy_seed: int, seeds: Sequence[int]) -> list[EpisodeResult]:
    torch.set_num_threads(1)  # one core per worker
    env = make_env(env_spec)
    try:
        policy = load_policy(policy_spec, env, seed=policy_seed)
        return [run_episode(env, policy, s) for s in seeds]
    finally:
        env.close()


def map_seed_chunks(fn: Callable[..., list[T]], seeds: Sequence[int], workers: int, *args: Any) -> list[list[T]]:
    """``fn(*args, chunk)`` on ``workers`` interleaved chunks of ``seeds``, in worker processes when
    ``workers`` > 1 (forkserver: no pybullet client is forked); the results in chunk order."""
    seeds = list(seeds)
    workers = max(1, min(workers, len(seeds), os.cpu_count() or 1))
    chunks = [seeds[i::workers] for i in range(workers)]
    if workers == 1:
        return [fn(*args, chunks[0])]
    with ProcessPoolExecutor(workers, mp_context=get_context("forkserver")) as pool:
        futures = [pool.submit(fn, *args, chunk) for chunk in chunks]
        return [f.result() for f in futures]


def evaluate(
    policy_spec: str, env_spec: EnvSpec, seeds: Sequence[int], workers: int = 1, policy_seed: int = 0
) -> list[EpisodeResult]:
    """Episodes of one policy on ``seeds``, in seed order; ``workers`` > 1 spreads them over processes."""
    parts = map_seed_chunks(_worker, seeds, workers, policy_spec, env_spec, policy_seed)
    by_seed = {r.seed: r for part in parts for r in part}
    return [by_seed[s] for s in seeds]


def record_video(policy_spec: str, env_spec: EnvSpec, seed: int, path: str, policy_seed: int = 0) -> EpisodeResult:
    """Fly one episode with the chase-camera renderer and save it as an MP4 (written atomically)."""
    env = make_env(env_spec, render_mode="rgb_array")
    try:
        policy = load_policy(policy_spec, env, seed=policy_seed)
        frames: list[np.ndarray] = []
        result = run_episode(env, policy, seed, frames)
        writer = VideoWriter(path, fps=env.metadata["render_fps"])
        for f in frames:
            writer.add(f)
        writer.close()
        return result
    finally:
        env.close()
