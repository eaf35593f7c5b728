"""``falter imitate``: behaviour cloning and DAgger from the FALTER expert, written on the SB3 policy
(the ``imitation`` library pins gymnasium 0.29 / SB3 2.2 and cannot be installed beside SB3 2.x here).

- **BC**: maximum likelihood of the expert's actions under the PPO policy's Gaussian (or, with
  ``loss: laplace``, a Laplace of the same mean and scale, whose mean fits the median instead; with
  ``loss: expectile``, the Gaussian whose forward mean fits a low expectile of the expert's commands; with
  ``policy.action_bins``, its categoricals over binned set-points: :mod:`falter_gym.agents.discrete`),
  on expert episodes from training worlds (saved as a reusable dataset ``.npz``).
- **DAgger** (Ross et al. 2011): after round 0 (BC), each round flies episodes where the expert acts
  with probability beta_r = beta0 * beta_decay^(r-1) and the learner otherwise; every visited state is
  labelled with the expert's action and added to the dataset; the policy is retrained on the aggregate.
- **Weight average** (``ema_decay``): an exponential moving average of the weights over every minibatch
  step flies the rounds and is saved; **model selection** (``select_rollouts``, ``select_episodes``:
  :mod:`falter_gym.agents.selection`): ``model.zip`` is the round's learner whose own rollouts, or whose
  episodes on held-out worlds, succeeded most.

- **Recurrent policy** (``policy.lstm_hidden``): sb3_contrib's ``RecurrentPPO``, fitted on windows of
  consecutive steps with a burn-in (:mod:`falter_gym.agents.recurrent`).

The result is an SB3 PPO model (``model.zip`` + ``model_vecnormalize.pkl``) that ``falter evaluate``
scores and ``falter train`` fine-tunes (``init_from``).
"""

from __future__ import annotations

import contextlib
import copy
import json
import math
import os
import tempfile
import time
import warnings
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnvWrapper, VecNormalize
from torch.optim.swa_utils import AveragedModel, get_ema_multi_avg_fn

from falter_gym.agents.augment import random_shift
from falter_gym.agents.config import (
    IMITATION_VALIDATION_OFFSET,
    RESOLVED_ENV_FILE,
    RESOLVED_EXPERT_FILE,
    SPLIT_FIRST_SEED,
    ImitateConfig,
    TrainConfig,
)
from falter_gym.agents.discrete import binned_space, from_bins, space_bins, to_bins
from falter_gym.agents.envs import make_env, save_resolved_env
from falter_gym.agents.evaluation import map_seed_chunks, split_seeds
from falter_gym.agents.memory import MAP_KEY, MemoryMapper, with_map
from falter_gym.agents.policies import SB3Policy, vecnormalize_path
from falter_gym.agents.recurrent import (
    episode_starts,
    is_recurrent,
    sequence_windows,
    sequential_actions,
    window_distribution,
)
from falter_gym.agents.selection import (
    KEPT_DIR,
    VALIDATION_FILE,
    candidates,
    install_model,
    kept_model,
    validate_models,
)
from falter_gym.agents.stacking import stack_dataset, stacked_space
from falter_gym.agents.train import TRAIN_SEED_STRIDE, build_model, save_model, save_normalizer
from falter_gym.config import atomic_write_text, new_file_mode, save_yaml
from falter_gym.envs.primitives import body_gap

DATASET_KEYS = ("depth", "state", "action", "episode")
#: Recorded with each step when the policy reads a memory image (falter_gym.agents.memory), and when the
#: loss is clearance-weighted (``ImitateConfig.clearance_weight``).
OPTIONAL_KEYS = (MAP_KEY, "gap", "mode")
#: Seed offsets, inside one run seed's block of training worlds, of round 0 and each DAgger round.
ROUND_STRIDE = 10_000


@dataclass
class Dataset:
    """Expert-labelled observations: ``depth (N, 1, H, W) uint8``, ``state (N, S) float32``,
    ``action (N, 4) float32`` (the expert's), ``episode (N,) int64`` (the episode's seed), for a
    memory-map policy ``map (N, bands, M, M) uint8`` (the memory image at each step), and for a
    clearance-weighted loss ``gap (N,) float32`` (:func:`guard_gap` at each step [m]), and for the auxiliary
    mode loss ``mode (N,) int8`` (the index in :data:`falter_gym.baselines.expert.PLAN_MODES` of the mode the
    expert's frame ended in: ``ImitateConfig.mode_weight``)."""

    depth: np.ndarray
    state: np.ndarray
    action: np.ndarray
    episode: np.ndarray
    map: np.ndarray | None = None
    gap: np.ndarray | None = None
    mode: np.ndarray | None = None

    def _keys(self) -> tuple[str, ...]:
        return DATASET_KEYS + tuple(k for k in OPTIONAL_KEYS if getattr(self, k) is not None)

    def __len__(self) -> int:
        return len(self.action)

    @classmethod
    def join(cls, parts: list[Dataset]) -> Dataset:
        """All ``parts`` in order, concatenated once (they must all hold the same keys)."""
        keys = parts[0]._keys()
        if any(p._keys() != keys for p in parts):
            raise ValueError(f"datasets with different keys cannot be joined: {sorted({p._keys() for p in parts})}")
        return cls(**{k: np.concatenate([getattr(p, k) for p in parts]) for k in keys})

    def save(self, path: str | os.PathLike[str]) -> None:
        """Compressed ``.npz``, written atomically."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.", suffix=".npz")
        os.fchmod(fd, new_file_mode())  # (mkstemp's 0o600 otherwise)
        os.close(fd)
        try:
            np.savez_compressed(tmp, **{k: getattr(self, k) for k in self._keys()})
            os.replace(tmp, path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> Dataset:
        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"dataset {path} does not exist")
        try:
            with np.load(path) as data:
                missing = [k for k in DATASET_KEYS if k not in data]
                if missing:
                    raise ValueError(f"dataset {path} lacks {missing}; expected keys {', '.join(DATASET_KEYS)}")
                out = cls(**{k: data[k] for k in DATASET_KEYS + OPTIONAL_KEYS if k in data})
        except ValueError:
            raise
        except Exception as err:  # noqa: BLE001
            raise ValueError(f"dataset {path} is not a readable .npz ({type(err).__name__}: {err})") from err
        n = len(out.action)
        if any(len(getattr(out, k)) != n for k in out._keys()) or out.action.ndim != 2:
            raise ValueError(f"dataset {path}: arrays of unequal length or a malformed action array")
        return out


def guard_gap(env: Any, info: dict[str, Any], lookahead: float) -> float:
    """The least gap [m] between the guard cylinder of the copter of ``env`` (a falter env, maybe wrapped)
    and its world's primitives (:func:`falter_gym.envs.primitives.body_gap`), at ``info``'s ``position``
    and ``lookahead`` [s] ahead at its ``velocity`` [m, m/s]; below 0: contact. It reads the world's true
    primitives: collection only."""
    base = env.unwrapped
    p = np.asarray(info["position"], float)
    points = np.stack([p, p + lookahead * np.asarray(info["velocity"], float)])
    gap = body_gap(points, base.world.primitives, base.vehicle.guard_radius, base.vehicle.body_height / 2.0)
    return float(gap.min())


def clearance_weights(gap: np.ndarray, weight: float, band: float) -> np.ndarray:
    """Per-sample loss weights ``1 + weight * clip(1 - gap / band, 0, 1)`` for gaps ``gap`` [m]
    (``ImitateConfig.clearance_weight``): 1 at ``band`` [m] and beyond, ``1 + weight`` at contact (gap <= 0)."""
    return 1.0 + weight * np.clip(1.0 - np.asarray(gap, np.float64) / band, 0.0, 1.0)


@dataclass(frozen=True)
class Takeover:
    """When the expert takes the controls from a DAgger learner (``ImitateConfig.takeover_clearance``):
    once the copter's guard cylinder, now or ``lookahead`` s ahead at its velocity, comes within ``clearance``
    [m] of a primitive (:func:`falter_gym.envs.primitives.body_gap`), for ``steps`` steps. It reads the
    world's true primitives: collection only."""

    clearance: float
    """[m] between the guard cylinder and the nearest primitive (below 0: contact)."""
    lookahead: float
    """[s] along the copter's current velocity."""
    steps: int

    @classmethod
    def of(cls, cfg: ImitateConfig) -> Takeover | None:
        if cfg.takeover_clearance is None:
            return None
        return cls(cfg.takeover_clearance, cfg.takeover_lookahead, cfg.takeover_steps)

    def due(self, env: Any, info: dict[str, Any]) -> bool:
        """Whether the copter of ``env`` (a falter env, maybe wrapped) at ``info``'s ``position`` and
        ``velocity`` [m, m/s] is this close to its world's primitives (:func:`guard_gap`)."""
        return guard_gap(env, info, self.lookahead) < self.clearance


def collect(
    env_spec: Any,
    expert_preset: str,
    learner_path: str | None,
    beta: float,
    max_steps: int,
    mix_seed: int,
    memory_map: int,
    memory_trail: bool,
    takeover: Takeover | None,
    gap_lookahead: float | None,
    record_mode: bool,
    seeds: list[int],
) -> tuple[Dataset, list[dict[str, float]]]:
    """Fly one episode per seed: the expert acts with probability ``beta`` per step, else the learner
    (``learner_path``, an SB3 zip, fed every observation so that its recurrent state spans the episode);
    every observation is labelled with the expert's action. With ``memory_map`` > 0 the memory image of
    that side [px] is recorded with every step (and given to the learner, which reads the same one), with
    the trail channel if ``memory_trail``. With ``takeover`` (and a learner) the expert also flies the
    ``takeover.steps`` steps after each state :meth:`Takeover.due` flags; such an episode's ``success`` is
    0 (``assisted_success``: whether it reached the goal all the same; ``takeovers``: how often). With
    ``gap_lookahead`` [s] each step records its :func:`guard_gap` (the dataset's ``gap``), with ``record_mode``
    the expert's mode (the dataset's ``mode``)."""
    from falter_gym.baselines import FalterExpert
    from falter_gym.baselines.expert import PLAN_MODES

    torch.set_num_threads(1)
    env = make_env(env_spec)
    try:
        expert = FalterExpert.from_env(env, expert_preset)
        learner = SB3Policy.load(learner_path, env) if learner_path is not None and beta < 1.0 else None
        mapper = MemoryMapper.from_env(env, memory_map, memory_trail) if memory_map else None
        parts: list[Dataset] = []
        stats = []
        for seed in seeds:
            rng = np.random.default_rng([mix_seed, seed])
            obs, info = env.reset(seed=seed)
            depth, state, action, images, gaps, modes = [], [], [], [], [], []
            memory, lstate, start, maps = expert.new_memory(0), None, np.array([True]), None
            done, steps, taken, expert_left = False, 0, 0, 0
            while not done and steps < max_steps:
                planned = expert.plan(obs["depth"], obs["state"], memory)  # (its predict, with the mode)
                label = np.clip(np.asarray(planned.action, np.float32), -1.0, 1.0)
                modes.append(PLAN_MODES.index(planned.mode))
                seen = obs
                if mapper is not None:
                    image, maps = mapper.push(obs["depth"][None], obs["state"][None], start, maps)
                    images.append(image[0])
                    seen = {**obs, MAP_KEY: image[0]}  # the learner reads the same image, rendered once
                act = label
                if learner is not None:
                    # The learner sees every frame, also those the expert flies, so that its frame stack
                    # and memory hold the whole episode, as when it flies alone.
                    learned, lstate = learner.predict(seen, lstate, start, deterministic=True)
                    if takeover is not None and not expert_left and takeover.due(env, info):
                        expert_left, taken = takeover.steps, taken + 1
                    if rng.random() >= beta and not expert_left:
                        act = learned
                    expert_left = max(expert_left - 1, 0)
                start = np.array([False])
                if gap_lookahead is not None:
                    gaps.append(guard_gap(env, info, gap_lookahead))
                depth.append(obs["depth"])
                state.append(obs["state"])
                action.append(label)
                obs, _, terminated, truncated, info = env.step(np.asarray(act, np.float32))
                done = terminated or truncated
                steps += 1
            parts.append(
                Dataset(
                    np.stack(depth),
                    np.stack(state).astype(np.float32),
                    np.stack(action),
                    np.full(steps, seed, np.int64),
                    np.stack(images) if mapper is not None else None,
                    np.asarray(gaps, np.float32) if gap_lookahead is not None else None,
                    np.asarray(modes, np.int8) if record_mode else None,
                )
            )
            success = float(info.get("is_success", False))
            stats.append({"seed": seed, "steps": steps, "success": success if not taken else 0.0,
                          "collision": float(info.get("collision", False))})  # fmt: skip
            if takeover is not None and learner is not None:
                stats[-1].update(assisted_success=success, takeovers=taken)
        return Dataset.join(parts), stats
    finally:
        env.close()


def collect_parallel(
    cfg: ImitateConfig, seeds: list[int], beta: float, learner_path: str | None, workers: int
) -> tuple[Dataset, list[dict[str, float]]]:
    takeover = Takeover.of(cfg)
    gap_lookahead = cfg.clearance_lookahead if cfg.clearance_weight > 0 else None
    parts = map_seed_chunks(
        collect, seeds, workers, cfg.env, cfg.expert, learner_path, beta, cfg.max_episode_steps, cfg.seed,
        cfg.policy.memory_map, cfg.policy.memory_trail, takeover, gap_lookahead, cfg.mode_weight > 0,
    )  # fmt: skip
    return Dataset.join([d for d, _ in parts]), [s for _, chunk in parts for s in chunk]


def obs_tensors(
    data: Dataset,
    idx: np.ndarray,
    norm: VecNormalize | None,
    device: torch.device,
    k: int = 1,
    shift: int = 0,
    rng: np.random.Generator | None = None,
) -> dict:
    """The policy's input for samples ``idx``: the state normalised, then (``k`` > 1) ``k`` steps stacked;
    with ``shift`` > 0 each image moved by a random offset of up to ``shift`` [px] drawn from ``rng``
    (:func:`falter_gym.agents.augment.random_shift`)."""
    if shift and rng is None:
        raise ValueError(f"shift {shift} needs an rng to draw the offsets from")
    if k == 1:
        depth, state = data.depth[idx], data.state[idx]
        if norm is not None:
            state = norm.normalize_obs({"state": state})["state"]
    else:  # normalise each stacked step as SB3Policy does before stacking; empty slots stay zero
        depth, state, valid = stack_dataset(data.depth, data.state, data.episode, idx, k)
        if norm is not None:
            m = data.state.shape[1]
            state = norm.normalize_obs({"state": state.reshape(-1, m)})["state"].reshape(len(idx), k, m)
            state = (state * valid[..., None]).reshape(len(idx), k * m)
    images = {"depth": depth} | ({MAP_KEY: data.map[idx]} if data.map is not None else {})
    if shift:
        images = {key: random_shift(image, shift, rng) for key, image in images.items()}
    out = {key: torch.as_tensor(np.ascontiguousarray(image), device=device) for key, image in images.items()}
    out["state"] = torch.as_tensor(np.asarray(state, np.float32), device=device)
    return out


def fit_optimizer(policy: Any, cfg: ImitateConfig, head: torch.nn.Module | None = None) -> torch.optim.Optimizer:
    """Lay out ``policy``'s conv weights for fitting (channels-last with ``cfg.channels_last``, else
    contiguous) and make its AdamW, after the layout: the optimizer's moments take the weights' layout; with
    ``head`` (:class:`ModeHead`) its weights too."""
    policy.to(memory_format=torch.channels_last if cfg.channels_last else torch.contiguous_format)
    params = list(policy.parameters()) + (list(head.parameters()) if head is not None else [])
    return torch.optim.AdamW(params, lr=cfg.learning_rate, weight_decay=cfg.weight_decay)


class ModeHead(torch.nn.Module):
    """The auxiliary classifier of ``ImitateConfig.mode_weight``: one linear layer from an SB3 actor-critic
    policy's actor latent (``mlp_extractor.forward_actor`` of its actor features, what the action mean is
    linear in) to one logit per expert mode (``n_modes``, :data:`falter_gym.baselines.expert.PLAN_MODES`).
    It lives only while fitting: the saved model is the SB3 policy alone."""

    def __init__(self, policy: Any, n_modes: int) -> None:
        super().__init__()
        self.linear = torch.nn.Linear(policy.mlp_extractor.latent_dim_pi, n_modes, device=policy.device)

    def forward(self, latent: torch.Tensor) -> torch.Tensor:
        return self.linear(latent)


def actor_latent(policy: Any, obs: dict) -> torch.Tensor:
    """``policy``'s actor latent for ``obs`` (SB3's ``get_distribution`` up to its action head)."""
    features = policy.extract_features(obs)
    if isinstance(features, tuple):  # (actor's, critic's) where the two do not share an extractor
        features = features[0]
    return policy.mlp_extractor.forward_actor(features)


def mode_accuracy(model: BaseAlgorithm, norm: VecNormalize | None, data: Dataset, head: ModeHead) -> float:
    """The share of ``data``'s steps whose expert mode (``data.mode``) is ``head``'s most likely one."""
    policy, hits, k = model.policy, 0, _stack_of(model, data)
    policy.set_training_mode(False)
    with torch.no_grad():
        for start in range(0, len(data), 1024):
            idx = np.arange(start, min(start + 1024, len(data)))
            logits = head(actor_latent(policy, obs_tensors(data, idx, norm, policy.device, k)))
            hits += int((logits.argmax(dim=1).cpu().numpy() == data.mode[idx]).sum())
    return hits / max(len(data), 1)


def forward_expectile_weights(target: torch.Tensor, mean: torch.Tensor, tau: float) -> torch.Tensor:
    """``(N, A)`` weights of squared errors of ``mean`` to ``target``: 1, but for the forward command (action 0)
    ``2 tau`` where the target lies above the mean and ``2 (1 - tau)`` below it (asymmetric least squares: the
    weighted error's minimiser is the ``tau``-expectile, 0.5 the mean)."""
    above = (target[:, 0] > mean[:, 0]).to(mean.dtype)
    weights = torch.ones_like(mean)
    weights[:, 0] = 2.0 * (tau * above + (1.0 - tau) * (1.0 - above))
    return weights


class ForwardExpectile:
    """The policy's diagonal Gaussian with the forward command's (action 0) squared error weighted
    asymmetrically: ``2 tau`` where the expert's command lies above the mean, ``2 (1 - tau)`` below it
    (``tau`` 0.5: the Gaussian itself). The maximum-likelihood mean of that dimension is the ``tau``-expectile
    of the expert's commands (asymmetric least squares), not a normalised density's mean; ``entropy`` is the
    Gaussian's. ``log_prob`` and ``entropy`` per sample, summed over the action dimensions."""

    def __init__(self, normal: Any, tau: float) -> None:
        self.normal, self.tau = normal, tau

    def log_prob(self, actions: torch.Tensor) -> torch.Tensor:
        mean, std = self.normal.mean, self.normal.stddev
        z2 = forward_expectile_weights(actions, mean.detach(), self.tau) * ((actions - mean) / std) ** 2
        return (-0.5 * z2 - torch.log(std) - 0.5 * math.log(2.0 * math.pi)).sum(dim=1)

    def entropy(self) -> torch.Tensor:
        return self.normal.entropy().sum(dim=1)


def action_likelihood(dist: Any, loss: str = "gaussian", expectile: float = 0.5) -> Any:
    """What BC maximises the likelihood under: the SB3 action distribution ``dist`` itself (``gaussian``;
    binned actions: its categoricals), or (``laplace``) the Laplace of its Gaussian's mean and std as
    location and scale, per action dimension, whose maximum-likelihood location is the median of the
    expert's actions rather than their mean. Either has ``log_prob(actions)`` and ``entropy()`` per sample
    (summed over the action dimensions)."""
    if loss == "gaussian":
        return dist
    if loss not in ("laplace", "expectile"):
        raise ValueError(f"loss {loss!r}: allowed values: gaussian, laplace, expectile")
    normal = dist.distribution
    if loss == "expectile":  # (ForwardExpectile, with ``expectile`` as its tau)
        return ForwardExpectile(normal, expectile)
    return torch.distributions.Independent(torch.distributions.Laplace(normal.mean, normal.stddev), 1)


def bc_step(
    policy: Any,
    optimizer: torch.optim.Optimizer,
    obs: dict,
    actions: torch.Tensor,
    ent_weight: float,
    loss: str = "gaussian",
    windows: tuple[torch.Tensor, int, int] | None = None,
    weights: torch.Tensor | None = None,
    expectile: float = 0.5,
    mode_aux: tuple[ModeHead, torch.Tensor, float] | None = None,
) -> float:
    """One minibatch step of BC on an SB3 actor-critic ``policy``: the negative log-likelihood of the
    expert's ``actions`` (under :func:`action_likelihood`'s ``loss``) minus ``ent_weight`` x entropy,
    the gradients of ``optimizer``'s weights (:func:`fit_optimizer`'s) clipped to norm 1. Returns the loss.
    For a recurrent policy ``windows`` is ``(starts, n_seq, burn_in)``: ``obs`` holds ``n_seq`` windows
    sequence-major and ``actions`` their fitted steps
    (:func:`falter_gym.agents.recurrent.window_distribution`). With ``weights`` (one per fitted sample) the
    log-likelihood term is their weighted mean (:func:`clearance_weights`); the entropy's mean is unweighted.
    With ``mode_aux`` ``(head, modes, weight)`` (feed-forward only) the loss adds ``weight`` x the cross-entropy
    of ``head`` (:class:`ModeHead`) on the actor latent against the expert's ``modes`` (indices, one per sample)."""
    aux = 0.0
    if windows is not None:
        dist = window_distribution(policy, obs, *windows)
    elif mode_aux is None:
        dist = policy.get_distribution(obs)  # the actor only: the loss has no value term
    else:
        latent = actor_latent(policy, obs)
        dist = policy._get_action_dist_from_latent(latent)
        head, modes, weight = mode_aux
        aux = weight * torch.nn.functional.cross_entropy(head(latent), modes)
    dist = action_likelihood(dist, loss, expectile)
    log_prob, entropy = dist.log_prob(actions), dist.entropy()
    nll = -log_prob.mean() if weights is None else -(weights * log_prob).sum() / weights.sum()
    total = nll - ent_weight * (entropy.mean() if entropy is not None else 0.0) + aux
    optimizer.zero_grad()
    total.backward()
    torch.nn.utils.clip_grad_norm_(optimizer.param_groups[0]["params"], 1.0)  # (the policy's, and the head's)
    optimizer.step()
    return float(total.detach())


def weight_average(policy: Any, decay: float) -> AveragedModel | None:
    """An exponential moving average of ``policy``'s weights (and buffers), ``decay`` per update: after
    updates with weights w_1, w_2, ... it holds w_1, then decay * previous + (1 - decay) * w_k. None for
    ``decay`` 0 (no averaging)."""
    if decay <= 0.0:
        return None
    return AveragedModel(policy, multi_avg_fn=get_ema_multi_avg_fn(decay), use_buffers=True)


def _average_state(average: AveragedModel | None) -> dict | None:
    return copy.deepcopy(average.state_dict()) if average is not None else None


@contextlib.contextmanager
def averaged_weights(policy: Any, average: AveragedModel | None) -> Iterator[None]:
    """``policy`` with ``average``'s weights inside the block and its own again after it (no average, or
    one never updated: its own throughout)."""
    if average is None or int(average.n_averaged) == 0:
        yield
        return
    own = copy.deepcopy(policy.state_dict())
    policy.load_state_dict(average.module.state_dict())
    try:
        yield
    finally:
        policy.load_state_dict(own)


def _held_out_errors(
    model: BaseAlgorithm, norm: VecNormalize, validation: Dataset | None, average: AveragedModel | None
) -> dict[str, float | None]:
    """The squared (``val_error``) and absolute (``val_abs_error``) action errors on ``validation`` of the
    weights a run saves (their average, if any)."""
    if validation is None:
        return {"val_error": None, "val_abs_error": None}
    with averaged_weights(model.policy, average):
        return {
            "val_error": action_error(model, norm, validation),
            "val_abs_error": action_error(model, norm, validation, absolute=True),
        }


def _save_run_model(model: BaseAlgorithm, norm: VecNormalize, path: Path, average: AveragedModel | None) -> None:
    """Save the weights a run flies and keeps (their average, if any) to ``path`` and its normaliser beside it."""
    with averaged_weights(model.policy, average):
        save_model(model, path)
    save_normalizer(norm, vecnormalize_path(path))


def bc_fit(
    model: BaseAlgorithm,
    norm: VecNormalize | None,
    data: Dataset,
    cfg: ImitateConfig,
    rng: np.random.Generator,
    validation: Dataset | None = None,
    epochs: int | None = None,
    average: AveragedModel | None = None,
    head: ModeHead | None = None,
) -> tuple[list[float], list[float]]:
    """Maximise the policy's log-likelihood of the expert actions (``cfg.loss``: :func:`action_likelihood`;
    plus an entropy bonus, AdamW weight decay) for ``epochs`` (default ``cfg.epochs``); returns every epoch's
    mean loss and held-out action error (squared, absolute for the laplace loss). With
    ``validation`` and ``cfg.select_best_epoch`` the weights of the epoch with the lowest held-out
    error are kept (early stopping on the imitation's own validation worlds). With ``average``
    (:func:`weight_average`) it is updated after every minibatch step, the held-out error is the averaged
    weights', and the epoch kept restores both the weights and their average. With ``head`` (:class:`ModeHead`,
    ``cfg.mode_weight`` > 0) the loss adds the mode cross-entropy (:func:`bc_step`) on the dataset's ``mode``."""
    policy = model.policy
    if head is not None and data.mode is None:
        raise ValueError(
            f"mode_weight {cfg.mode_weight} needs the dataset's mode key (recorded by collections with mode_weight "
            "> 0; a dataset= file without it has none): allowed: mode_weight 0"
        )
    optimizer = fit_optimizer(policy, cfg, head)
    starts = episode_starts(data.episode) if is_recurrent(model) else None
    weights = None
    if cfg.clearance_weight > 0:
        if data.gap is None:
            raise ValueError(
                f"clearance_weight {cfg.clearance_weight} needs the dataset's gap key (recorded by collections with "
                "clearance_weight > 0; a dataset= file without it cannot be weighted): allowed: clearance_weight 0"
            )
        weights = clearance_weights(data.gap, cfg.clearance_weight, cfg.clearance_band).astype(np.float32)
    losses: list[float] = []
    errors: list[float] = []
    best = (float("inf"), copy.deepcopy(policy.state_dict()), _average_state(average))
    for _ in range(cfg.epochs if epochs is None else epochs):
        policy.set_training_mode(True)
        total, batches = 0.0, 0
        for idx, fitted, windows in minibatches(model, data, cfg, rng, starts):
            obs = obs_tensors(data, idx, norm, policy.device, cfg.policy.frame_stack, cfg.augment_shift, rng)
            actions = torch.as_tensor(_labels(model, data.action[fitted]), device=policy.device)
            w = None if weights is None else torch.as_tensor(weights[fitted], device=policy.device)
            aux = None
            if head is not None:
                aux = (
                    head,
                    torch.as_tensor(data.mode[fitted], dtype=torch.long, device=policy.device),
                    cfg.mode_weight,
                )
            total += bc_step(
                policy, optimizer, obs, actions, cfg.ent_weight, cfg.loss, windows, w, cfg.forward_expectile, aux
            )
            if average is not None:
                average.update_parameters(policy)
            batches += 1
        losses.append(total / max(batches, 1))
        if validation is not None and len(validation):
            with averaged_weights(policy, average):
                errors.append(action_error(model, norm, validation, absolute=cfg.loss == "laplace"))
            if errors[-1] < best[0]:
                best = (errors[-1], copy.deepcopy(policy.state_dict()), _average_state(average))
    if errors and cfg.select_best_epoch:
        policy.load_state_dict(best[1])
        if average is not None:
            average.load_state_dict(best[2])
    policy.to(memory_format=torch.contiguous_format)
    policy.set_training_mode(False)
    return losses, errors


def action_error(
    model: BaseAlgorithm, norm: VecNormalize | None, data: Dataset, batch: int = 1024, absolute: bool = False
) -> float:
    """Mean squared (``absolute``: absolute) error between the policy's deterministic actions (clipped to
    [-1, 1]) and the expert's, over ``data`` and the action dimensions."""
    if len(data) == 0:
        return float("nan")
    policy = model.policy
    policy.set_training_mode(False)
    chunks = [np.arange(start, min(start + batch, len(data))) for start in range(0, len(data), batch)]
    k = _stack_of(model, data)
    if is_recurrent(model):  # flown in order, the LSTM state carried from step to step as in an episode
        starts = torch.as_tensor(episode_starts(data.episode), dtype=torch.float32, device=policy.device)
        tensors = ((obs_tensors(data, idx, norm, policy.device, k), starts[idx]) for idx in chunks)
        acts = [sequential_actions(policy, tensors, len(data))]
    else:
        with torch.no_grad():
            acts = [
                policy._predict(obs_tensors(data, idx, norm, policy.device, k), True).cpu().numpy() for idx in chunks
            ]
    diff = np.clip(_continuous(model, np.concatenate(acts)), -1.0, 1.0) - data.action
    errs = [(np.abs(diff[idx]) if absolute else diff[idx] ** 2).sum() for idx in chunks]  # (summed per chunk)
    return float(np.sum(errs) / data.action.size)


def minibatches(
    model: BaseAlgorithm, data: Dataset, cfg: ImitateConfig, rng: np.random.Generator, starts: np.ndarray | None
) -> Iterator[tuple[np.ndarray, np.ndarray, tuple[torch.Tensor, int, int] | None]]:
    """One epoch's minibatches as ``(input steps, fitted steps, windows)``: for a feed-forward policy
    ``cfg.batch_size`` steps in random order (both the same, no windows); for a recurrent one (``starts``:
    :func:`falter_gym.agents.recurrent.episode_starts` of ``data``) ``cfg.batch_size // cfg.seq_len``
    windows of :func:`falter_gym.agents.recurrent.sequence_windows`, sequence-major, their fitted steps,
    and ``(starts, n_seq, burn_in)`` for :func:`bc_step`."""
    if starts is None:
        order = rng.permutation(len(data))
        for start in range(0, len(order), cfg.batch_size):
            idx = order[start : start + cfg.batch_size]
            yield idx, idx, None
        return
    windows = sequence_windows(len(data), cfg.seq_len, cfg.burn_in, rng)
    n_seq = max(1, cfg.batch_size // cfg.seq_len)
    device = model.policy.device
    for start in range(0, len(windows), n_seq):
        block = windows[start : start + n_seq]
        flags = torch.as_tensor(starts[block].reshape(-1), dtype=torch.float32, device=device)
        yield block.reshape(-1), block[:, cfg.burn_in :].reshape(-1), (flags, len(block), cfg.burn_in)


class SpacesOnly(VecEnvWrapper):
    """Gives a model built for imitation its observation space (stacked, with a memory map) and action
    space (binned); imitation never steps it."""

    def reset(self) -> Any:
        raise RuntimeError("SpacesOnly only carries spaces for building a model")

    def step_wait(self) -> Any:
        raise RuntimeError("SpacesOnly only carries spaces for building a model")


def _labels(model: BaseAlgorithm, actions: np.ndarray) -> np.ndarray:
    """The expert's continuous actions as the model's action space holds them (bin indices if binned)."""
    bins = space_bins(model.action_space)
    return to_bins(actions, bins) if bins else actions


def _continuous(model: BaseAlgorithm, actions: np.ndarray) -> np.ndarray:
    """The model's actions in the env's continuous box (set-points if binned)."""
    bins = space_bins(model.action_space)
    return from_bins(actions, bins) if bins else actions


def _stack_of(model: BaseAlgorithm, data: Dataset) -> int:
    """Recorded observations stacked in the model's input (1 for a plain policy)."""
    return int(model.observation_space["depth"].shape[0]) // int(data.depth.shape[1])


def train_config_of(cfg: ImitateConfig) -> TrainConfig:
    """The PPO config whose networks the imitation model has (so ``init_from`` fits exactly)."""
    return TrainConfig(
        name=cfg.name, runs_dir=cfg.runs_dir, algo="ppo", env=cfg.env, n_envs=1, vec_env="dummy",
        seed=cfg.seed, policy=cfg.policy, ppo=cfg.ppo, device=cfg.device,
    )  # fmt: skip


def imitation_model(cfg: ImitateConfig) -> tuple[BaseAlgorithm, VecNormalize]:
    """A fresh model of ``cfg.policy`` for imitation (its observation space stacked and with a memory map,
    its actions binned, as the policy config says) and the ``VecNormalize`` of the ``state`` statistics it
    is trained with (updated from the dataset, not from rollouts; nothing steps its env)."""
    norm = VecNormalize(
        DummyVecEnv([lambda: make_env(cfg.env)]), norm_obs_keys=["state"], norm_reward=True, training=False
    )
    space = stacked_space(norm.observation_space, cfg.policy.frame_stack)
    if cfg.policy.memory_map:
        space = with_map(space, cfg.policy.memory_map, cfg.policy.memory_trail)
    bins = cfg.policy.action_bins
    action_space = binned_space(norm.action_space, bins) if bins else norm.action_space
    plain = space == norm.observation_space and action_space == norm.action_space
    return build_model(train_config_of(cfg), norm if plain else SpacesOnly(norm, space, action_space)), norm


def dagger_rounds(cfg: ImitateConfig) -> int:
    """The DAgger rounds a run makes after round 0: ``cfg.rounds`` for method dagger, none for bc."""
    return cfg.rounds if cfg.method == "dagger" else 0


def round_worlds(cfg: ImitateConfig, r: int) -> range:
    """The training worlds of round ``r`` as offsets [seeds] from the run seed's first training world
    (``cfg.seed * TRAIN_SEED_STRIDE``), each round ``ROUND_STRIDE`` apart: round 0's expert episodes, DAgger
    round ``r``'s learner-driven episodes, and after the last round (``r = rounds + 1``) the ``select_rollouts``."""
    rounds = dagger_rounds(cfg)
    if not 0 <= r <= rounds + 1:
        raise ValueError(f"round {r}: a run of rounds={rounds} has rounds 0..{rounds + 1}")
    count = cfg.expert_episodes if r == 0 else cfg.episodes_per_round if r <= rounds else cfg.select_rollouts
    return range(r * ROUND_STRIDE, r * ROUND_STRIDE + count)


def training_world_offsets(cfg: ImitateConfig) -> list[range]:
    """Every block of :func:`round_worlds` the run flies (none for round 0 of a ``dataset`` run, none after the
    last round without ``select_rollouts``)."""
    rounds = dagger_rounds(cfg)
    blocks = [round_worlds(cfg, r) for r in range(rounds + 2)]
    if cfg.dataset is not None:
        blocks[0] = range(0)
    if not cfg.select_rollouts:
        blocks.pop()
    return [b for b in blocks if b]


def warn_on_shared_worlds(cfg: ImitateConfig) -> None:
    """Warn when the run's training worlds (:func:`training_world_offsets`) overlap each other or run past its
    run seed's block of ``TRAIN_SEED_STRIDE`` worlds into the next run seed's (a DAgger run of 10 or more
    rounds does: ``ROUND_STRIDE`` x rounds >= ``TRAIN_SEED_STRIDE``); the run is kept as configured so that
    earlier runs reproduce."""
    blocks = training_world_offsets(cfg)
    past = [b for b in blocks if b[-1] >= TRAIN_SEED_STRIDE]
    crowded = [a for a, b in zip(blocks, blocks[1:]) if a[-1] >= b.start]  # (blocks in order of their start)
    if past:
        warnings.warn(
            f"rounds={cfg.rounds}: {len(past)} of the run's {len(blocks)} world blocks lie past its run seed's "
            f"{TRAIN_SEED_STRIDE} training worlds (seed={cfg.seed}; rounds are {ROUND_STRIDE} worlds apart), in "
            f"the worlds of seed={cfg.seed + 1}'s run: the two runs share those worlds",
            stacklevel=2,
        )
    if crowded:
        warnings.warn(
            f"expert_episodes={cfg.expert_episodes}, episodes_per_round={cfg.episodes_per_round}, "
            f"select_rollouts={cfg.select_rollouts}: more than {ROUND_STRIDE} episodes in a block, so some worlds "
            "are flown in two blocks",
            stacklevel=2,
        )


def imitate(cfg: ImitateConfig, workers: int = 1) -> Path:
    """Run BC or DAgger per ``cfg``; returns the saved model's path."""
    from falter_gym.baselines.expert import PLAN_MODES, load_expert_config  # (lazily, as in collect)

    out = Path(cfg.runs_dir) / cfg.name
    if (out / "model.zip").exists():
        raise FileExistsError(f"{out} already holds a model; pick another name=")
    warn_on_shared_worlds(cfg)
    out.mkdir(parents=True, exist_ok=True)
    save_yaml(cfg, out / "config.yaml")
    save_resolved_env(cfg.env, out / RESOLVED_ENV_FILE)
    save_yaml(load_expert_config(cfg.expert), out / RESOLVED_EXPERT_FILE)
    rng = np.random.default_rng(cfg.seed)
    torch.manual_seed(cfg.seed)
    torch.set_num_threads(cfg.torch_threads)
    wall0 = time.perf_counter()

    model, norm = imitation_model(cfg)
    base = SPLIT_FIRST_SEED["train"] + cfg.seed * TRAIN_SEED_STRIDE

    val_seeds = split_seeds("test", cfg.validation_episodes, IMITATION_VALIDATION_OFFSET)
    validation, _ = collect_parallel(cfg, val_seeds, 1.0, None, workers) if val_seeds else (None, [])

    if cfg.dataset is not None:
        data = Dataset.load(cfg.dataset)
        stats: list[dict[str, float]] = []
        memory_map = cfg.policy.memory_map
        want = model.observation_space[MAP_KEY].shape if memory_map else None
        if (None if data.map is None else data.map.shape[1:]) != want:
            raise ValueError(
                f"dataset {cfg.dataset}: memory images {None if data.map is None else data.map.shape[1:]} do not fit "
                f"policy.memory_map {memory_map}, policy.memory_trail {cfg.policy.memory_trail} ({want})"
            )
    else:
        data, stats = collect_parallel(cfg, [base + k for k in round_worlds(cfg, 0)], 1.0, None, workers)
    data.save(out / "dataset_round0.npz")
    norm.obs_rms["state"].update(data.state.astype(np.float64))
    log = [
        {
            "round": 0,
            "beta": 1.0,
            "samples": len(data),
            "episodes": stats,
            "untrained_val_error": action_error(model, norm, validation) if validation is not None else None,
        }
    ]
    average = weight_average(model.policy, cfg.ema_decay)
    head = ModeHead(model.policy, len(PLAN_MODES)) if cfg.mode_weight > 0 else None

    def mode_log() -> dict[str, float]:
        if head is None or validation is None or not len(validation):
            return {}
        with averaged_weights(model.policy, average):
            return {"val_mode_accuracy": mode_accuracy(model, norm, validation, head)}

    train0 = time.perf_counter()
    losses, errors = bc_fit(model, norm, data, cfg, rng, validation, average=average, head=head)
    train_time = time.perf_counter() - train0
    log[0].update(
        loss=losses, epoch_val_error=errors, **_held_out_errors(model, norm, validation, average), **mode_log()
    )

    rounds = dagger_rounds(cfg)
    kept, keep = out / KEPT_DIR, bool(cfg.select_rollouts or cfg.select_episodes)
    if keep:
        kept.mkdir(exist_ok=True)
    for r in range(1, rounds + 1):
        beta = cfg.beta0 * cfg.beta_decay ** (r - 1)
        learner = kept_model(kept, r - 1) if keep else (out / f".learner_round{r}.zip")
        _save_run_model(model, norm, learner, average)
        new, stats = collect_parallel(cfg, [base + k for k in round_worlds(cfg, r)], beta, str(learner), workers)
        if not keep:
            learner.unlink()
            vecnormalize_path(learner).unlink()
        data = Dataset.join([data, new])
        norm.obs_rms["state"].update(new.state.astype(np.float64))
        train0 = time.perf_counter()
        epochs = cfg.round_epochs if r < rounds else None
        losses, errors = bc_fit(model, norm, data, cfg, rng, validation, epochs, average, head)
        train_time += time.perf_counter() - train0
        log.append(
            {"round": r, "beta": beta, "samples": len(data), "episodes": stats, "loss": losses,
             "epoch_val_error": errors, **_held_out_errors(model, norm, validation, average), **mode_log()}
        )  # fmt: skip

    data.save(out / "dataset.npz")
    selected, models = None, []
    if keep:
        last = kept_model(kept, rounds)
        _save_run_model(model, norm, last, average)
        models = candidates(log, cfg.select_max_beta)
    if cfg.select_rollouts:
        worlds = [base + k for k in round_worlds(cfg, rounds + 1)]
        _, stats = collect_parallel(cfg, worlds, 0.0, str(last), workers)
        flown = {e["round"] - 1: e["episodes"] for e in log[1:]} | {rounds: stats}
        successes = {m: float(np.mean([x["success"] for x in flown[m]])) for m in models}
        selected = max(successes, key=lambda m: (successes[m], m))  # the later model on a tie
        selection = {"success": successes, "selected": selected, "final_rollouts": stats}
        atomic_write_text(out / "selection.json", json.dumps(selection, indent=2))
    if cfg.select_episodes:
        validation = validate_models(kept, models, cfg.env, cfg.select_episodes, workers)
        atomic_write_text(out / VALIDATION_FILE, json.dumps(validation, indent=2))
        selected = validation["selected"]
    if keep:
        install_model(kept_model(kept, selected), out)  # its files as written, the normaliser of its own rollouts
    else:
        _save_run_model(model, norm, out / "model.zip", average)
    norm.close()
    wall = time.perf_counter() - wall0
    atomic_write_text(out / "imitation_log.json", json.dumps(log, indent=2))
    atomic_write_text(
        out / "train_summary.json",
        json.dumps(
            {
                "algo": cfg.method,
                "timesteps": int(len(data)),
                "wall_time_s": wall,
                "workers": workers,
                "train_time_s": train_time,
                **({"selected_round": selected} if selected is not None else {}),
            },
            indent=2,
        ),
    )
    return out / "model.zip"
