"""Imitation speed (issue 4): where a memory-map DAgger run's time goes, each change against its baseline
measured in the same run.

* **Fitting**: BC minibatch steps (``falter_gym.agents.imitate.bc_step``) of the memory-map policy of
  ``configs/agents/dagger_long.yaml`` (``policy.memory_map=48``: NatureCNN on the 64x48 depth image and
  on the 3x48x48 memory image, batch 256, ``torch_threads`` 2) on random samples (the speed does not
  depend on the values), one model with its conv weights in channels-last layout (the default,
  ``channels_last: true``), one contiguous, stepped on the same minibatches alternately, batch by batch
  (a busy host's slow phases shift single passes by ~30 % here and hardly move the ratio): samples per
  second of each and the median over batches of the per-batch time ratio.
* **Recurrent fitting** (``policy.lstm_hidden=128``): BC minibatch steps of the same policy with an LSTM
  before its actor head (``falter_gym.agents.recurrent``: 8 windows of 16 burn-in + 32 fitted steps, the
  config's ``seq_len`` and ``burn_in``) against the feed-forward one's (256 steps in random order), both
  fitting 256 samples a step, on the same random samples (episodes of 200 steps), alternately.
* **Augmentation** (``augment_shift=2``): the random shift of one minibatch's images (the depth frame and
  the memory map), as ``falter_gym.agents.augment.shifted`` slices them and as its per-pixel gather
  reference does, alternately, beside the median minibatch step above.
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

from falter_gym.agents.augment import shifted, shifted_gather
from falter_gym.agents.config import SPLIT_FIRST_SEED, ImitateConfig, load_run_config
from falter_gym.agents.envs import make_env
from falter_gym.agents.imitate import (
    Dataset,
    bc_step,
    collect,
    fit_optimizer,
    imitation_model,
    minibatches,
    obs_tensors,
)
from falter_gym.agents.memory import MAP_KEY, with_map
from falter_gym.agents.policies import SB3Policy
from falter_gym.agents.recurrent import episode_starts

LEARNER = Path(__file__).resolve().parents[1] / "models" / "dagger_long_map" / "model.zip"


def fit_times(cfg: ImitateConfig, data: Dataset) -> dict[bool, list[float]]:
    """Seconds per minibatch step over ``data`` of two fresh models with the same weights, one with
    channels-last conv weights (key True), one contiguous (False), stepped alternately, batch by batch."""
    models = {}
    for layout in (True, False):
        torch.manual_seed(cfg.seed)
        model, spaces = imitation_model(cfg)
        spaces.close()
        policy = model.policy
        optimizer = fit_optimizer(policy, dataclasses.replace(cfg, channels_last=layout))
        policy.set_training_mode(True)
        models[layout] = (policy, optimizer)
    times: dict[bool, list[float]] = {True: [], False: []}
    order = np.random.default_rng(0).permutation(len(data))
    for i, start in enumerate(range(0, len(order), cfg.batch_size)):
        idx = order[start : start + cfg.batch_size]
        obs = obs_tensors(data, idx, None, torch.device("cpu"))
        actions = torch.as_tensor(data.action[idx])
        for layout in (True, False) if i % 2 == 0 else (False, True):
            policy, optimizer = models[layout]
            t0 = time.perf_counter()
            bc_step(policy, optimizer, obs, actions, cfg.ent_weight)
            times[layout].append(time.perf_counter() - t0)
    return times


def recurrent_fit_times(cfg: ImitateConfig, data: Dataset, hidden: int = 128) -> dict[int, list[float]]:
    """Seconds per minibatch step over ``data`` of the feed-forward policy (key 0) and of the same policy
    with an LSTM of ``hidden`` units (key ``hidden``), each on its own minibatches of ``cfg.batch_size``
    fitted samples (:func:`falter_gym.agents.imitate.minibatches`), stepped alternately, batch by batch."""
    models = {}
    for lstm in (0, hidden):
        config = dataclasses.replace(cfg, policy=dataclasses.replace(cfg.policy, lstm_hidden=lstm))
        torch.manual_seed(cfg.seed)
        model, norm = imitation_model(config)
        norm.close()
        optimizer = fit_optimizer(model.policy, config)
        model.policy.set_training_mode(True)
        starts = episode_starts(data.episode) if lstm else None
        batches = list(minibatches(model, data, config, np.random.default_rng(0), starts))
        models[lstm] = (model.policy, optimizer, config, batches)
    times: dict[int, list[float]] = {0: [], hidden: []}
    for i in range(min(len(m[3]) for m in models.values())):
        for lstm in (0, hidden) if i % 2 == 0 else (hidden, 0):
            policy, optimizer, config, batches = models[lstm]
            idx, fitted, windows = batches[i]
            obs = obs_tensors(data, idx, None, torch.device("cpu"))
            actions = torch.as_tensor(data.action[fitted])
            t0 = time.perf_counter()
            bc_step(policy, optimizer, obs, actions, config.ent_weight, config.loss, windows)
            times[lstm].append(time.perf_counter() - t0)
    return times


def shift_times(data: Dataset, batch: int, max_shift: int, batches: int) -> dict[str, list[float]]:
    """Seconds to shift one minibatch's images (depth and map, each image its own random offset) by the
    sliced implementation and by the gather reference, alternately, over ``batches`` minibatches."""
    rng = np.random.default_rng(0)
    times: dict[str, list[float]] = {"sliced": [], "gather": []}
    for i in range(batches):
        idx = rng.choice(len(data), batch, replace=False)
        images = [data.depth[idx], data.map[idx]]
        offsets = [rng.integers(-max_shift, max_shift + 1, size=(2, batch)) for _ in images]
        for name in ("sliced", "gather") if i % 2 == 0 else ("gather", "sliced"):
            shift = shifted if name == "sliced" else shifted_gather
            t0 = time.perf_counter()
            for image, (dy, dx) in zip(images, offsets, strict=True):
                shift(image, dy, dx)
            times[name].append(time.perf_counter() - t0)
    return times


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
        data, _ = collect(
            cfg.env, cfg.expert, str(LEARNER), 0.25, cfg.max_episode_steps, 0, size, False, None, None, seeds
        )
        return (time.perf_counter() - t0) / len(data) * 1e3


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3, help="collection timings of each kind, alternately")
    parser.add_argument("--batches", type=int, default=40, help="minibatches (of the config's size) each model steps")
    parser.add_argument("--episodes", type=int, default=3, help="episodes per collection timing")
    args = parser.parse_args()
    cfg = load_run_config(ImitateConfig, "dagger_long", "agents", ["policy.memory_map=48"])
    torch.set_num_threads(cfg.torch_threads)

    norm = VecNormalize(DummyVecEnv([lambda: make_env(cfg.env)]), norm_obs_keys=["state"], training=False)
    space = with_map(norm.observation_space, cfg.policy.memory_map)
    data = random_dataset(space, norm.action_space, args.batches * cfg.batch_size, np.random.default_rng(0))
    fit_times(cfg, random_dataset(space, norm.action_space, 2 * cfg.batch_size, np.random.default_rng(1)))
    times_fit = fit_times(cfg, data)  # after a warm-up of two batches each
    norm.close()
    n = cfg.batch_size
    ratios = [b / a for a, b in zip(times_fit[True], times_fit[False])]
    print(f"fitting, {args.batches} minibatches of {n}, alternately per batch, torch_threads {cfg.torch_threads}")
    for layout, label in ((True, "channels-last weights (default)"), (False, "contiguous weights")):
        print(f"  {label:32s} {n / statistics.median(times_fit[layout]):7.0f} samples/s  (median batch)")
    q = np.percentile(ratios, [25, 75])
    print(
        f"  contiguous / channels-last time per batch: median {statistics.median(ratios):.2f}x (IQR {q[0]:.2f}-{q[1]:.2f})"
    )

    episodes = dataclasses.replace(data, episode=np.arange(len(data)) // 200)
    rec = recurrent_fit_times(cfg, random_dataset(space, norm.action_space, 4 * n, np.random.default_rng(2)))
    rec = recurrent_fit_times(cfg, episodes)  # after a warm-up
    print(
        f"recurrent fitting, {n} fitted samples a minibatch, alternately per batch, torch_threads {cfg.torch_threads}"
    )
    for lstm, label in ((0, "feed-forward (default)"), (128, "LSTM 128, burned-in windows")):
        print(f"  {label:32s} {n / statistics.median(rec[lstm]):7.0f} fitted samples/s  (median batch)")
    ratio = statistics.median([b / a for a, b in zip(rec[0], rec[128], strict=True)])
    print(f"  LSTM / feed-forward time per batch: median {ratio:.2f}x")

    step = statistics.median(times_fit[True])
    shifts = shift_times(data, n, 2, args.batches)
    print(f"augmentation, augment_shift 2, {args.batches} minibatches of {n} (depth and memory map)")
    for name, label in (("sliced", "sliced (augment.shifted)"), ("gather", "per-pixel gather reference")):
        t = statistics.median(shifts[name])
        print(f"  {label:32s} {t * 1e3:7.2f} ms per minibatch  ({t / step:.2f}x a fitting step)")
    ratio = statistics.median([g / s for s, g in zip(shifts["sliced"], shifts["gather"], strict=True)])
    print(f"  gather / sliced time per minibatch: median {ratio:.2f}x")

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
