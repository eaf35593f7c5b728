"""Imitation speed (issue 4): where a memory-map DAgger run's time goes, each change against its baseline
measured in the same run.

* **Fitting**: BC passes (``falter_gym.agents.imitate.bc_fit``) of the memory-map policy of
  ``configs/agents/dagger_long.yaml`` (``policy.memory_map=48``: NatureCNN on the 64x48 depth image and
  on the 3x48x48 memory image, batch 256, ``torch_threads`` 2) over a dataset of random samples (the
  speed does not depend on the values), with the conv weights in channels-last layout (the default,
  ``channels_last: true``) and in the contiguous layout, timed alternately ``--repeats`` times:
  samples per second and the ratio.
* **Collection**: one DAgger round's episodes (``imitate.collect``, beta 0.25, the shipped
  ``models/dagger_long_map`` as the learner, the expert labelling every step): per labelled step, with
  the memory image rendered once for the dataset and the learner (the default) and with the learner
  rendering its own copy of it, alternately.

    PYTHONPATH=. python benchmarks/imitation_speed.py [--repeats 3] [--batches 40] [--episodes 3]

Run it on an idle machine (two cores): the fitting uses both.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import statistics
import time
from collections.abc import Iterator
from pathlib import Path
from unittest import mock

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

from falter_gym.agents.config import SPLIT_FIRST_SEED, ImitateConfig, load_run_config
from falter_gym.agents.envs import make_env
from falter_gym.agents.imitate import Dataset, _SpacesOnly, bc_fit, collect, train_config_of
from falter_gym.agents.memory import MAP_KEY, with_map
from falter_gym.agents.policies import SB3Policy
from falter_gym.agents.train import build_model

LEARNER = Path(__file__).resolve().parents[1] / "models" / "dagger_long_map" / "model.zip"


def fit_rate(cfg: ImitateConfig, norm: VecNormalize, data: Dataset, channels_last: bool) -> float:
    """Samples per second of one BC pass over ``data`` with the given weight layout (a fresh model)."""
    space = with_map(norm.observation_space, cfg.policy.memory_map)
    model = build_model(train_config_of(cfg), _SpacesOnly(norm, space, norm.action_space))
    run = dataclasses.replace(cfg, channels_last=channels_last, select_best_epoch=False)
    t0 = time.perf_counter()
    bc_fit(model, None, data, run, np.random.default_rng(0), epochs=1)
    return len(data) / (time.perf_counter() - t0)


def random_dataset(space: gym.spaces.Dict, actions: gym.spaces.Box, n: int, rng: np.random.Generator) -> Dataset:
    """``n`` samples of random images, states and actions in the shapes of ``space`` (with its map) and
    ``actions``."""
    return Dataset(
        depth=rng.integers(0, 256, (n, *space["depth"].shape), dtype=np.uint8),
        state=rng.normal(size=(n, *space["state"].shape)).astype(np.float32),
        action=rng.uniform(-1, 1, (n, *actions.shape)).astype(np.float32),
        episode=np.zeros(n, np.int64),
        map=rng.integers(0, 256, (n, *space[MAP_KEY].shape), dtype=np.uint8),
    )


@contextlib.contextmanager
def learner_renders_its_own() -> Iterator[None]:
    """The learner fed the observation without the collection's image, so it renders its own."""
    predict = SB3Policy.predict

    def without_map(self: SB3Policy, observation: dict, *args: object, **kwargs: object) -> object:
        return predict(self, {k: v for k, v in observation.items() if k != MAP_KEY}, *args, **kwargs)

    with mock.patch.object(SB3Policy, "predict", without_map):
        yield


def collect_ms(cfg: ImitateConfig, seeds: list[int], own_map: bool) -> float:
    """Milliseconds per labelled step of a beta-0.25 DAgger round on ``seeds`` (one process)."""
    with learner_renders_its_own() if own_map else contextlib.nullcontext():
        t0 = time.perf_counter()
        size = cfg.policy.memory_map  # the shipped learner's (48)
        data, _ = collect(cfg.env, cfg.expert, str(LEARNER), 0.25, cfg.max_episode_steps, 0, size, seeds)
        return (time.perf_counter() - t0) / len(data) * 1e3


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--batches", type=int, default=40, help="minibatches of 256 per fitting pass")
    parser.add_argument("--episodes", type=int, default=3, help="episodes per collection timing")
    args = parser.parse_args()
    cfg = load_run_config(ImitateConfig, "dagger_long", "agents", ["policy.memory_map=48"])
    torch.set_num_threads(cfg.torch_threads)

    norm = VecNormalize(DummyVecEnv([lambda: make_env(cfg.env)]), norm_obs_keys=["state"], training=False)
    space = with_map(norm.observation_space, cfg.policy.memory_map)
    data = random_dataset(space, norm.action_space, args.batches * cfg.batch_size, np.random.default_rng(0))
    warm = random_dataset(space, norm.action_space, cfg.batch_size, np.random.default_rng(1))
    fit_rate(cfg, norm, warm, True)  # warm-up
    rates: dict[bool, list[float]] = {True: [], False: []}
    for r in range(args.repeats):
        for layout in (True, False) if r % 2 == 0 else (False, True):
            rates[layout].append(fit_rate(cfg, norm, data, layout))
    norm.close()
    cl, cont = statistics.median(rates[True]), statistics.median(rates[False])
    print(f"fitting, {len(data)} samples a pass, {args.repeats} passes each, torch_threads {cfg.torch_threads}")
    print(
        f"  channels-last weights (default)  {cl:7.0f} samples/s  (runs {', '.join(f'{x:.0f}' for x in rates[True])})"
    )
    print(
        f"  contiguous weights               {cont:7.0f} samples/s  (runs {', '.join(f'{x:.0f}' for x in rates[False])})"
    )
    print(f"  channels-last / contiguous = {cl / cont:.2f}x the samples per second")

    torch.set_num_threads(1)  # as collect() runs in each worker
    seeds = list(range(SPLIT_FIRST_SEED["train"] + 10_000, SPLIT_FIRST_SEED["train"] + 10_000 + args.episodes))
    collect_ms(cfg, seeds[:1], False)  # warm-up (numba's caches, the model load)
    times: dict[bool, list[float]] = {True: [], False: []}
    for r in range(args.repeats):
        for own in (True, False) if r % 2 == 0 else (False, True):
            times[own].append(collect_ms(cfg, seeds, own))
    shared, own = statistics.median(times[False]), statistics.median(times[True])
    print(f"collection, beta 0.25, {args.episodes} training worlds, learner {LEARNER.parent.name}, one process")
    print(f"  image rendered once (default)    {shared:6.2f} ms per labelled step")
    print(f"  the learner renders its own      {own:6.2f} ms per labelled step")
    print(f"  own / once = {own / shared:.2f}x the time")


if __name__ == "__main__":
    main()
