"""An expert anchor for PPO fine-tuning: between PPO updates, a few supervised steps pull the actor's mean
action back toward the expert's actions on an imitation dataset (``falter imitate``'s ``dataset.npz``).

PPO fine-tuning of an imitation policy drifts: at ``ppo_finetune``'s learning rate (5e-5) the teacher-taught
DAgger policy fell from 0.650 to 0.240 success on 200 validation worlds over 210k steps (README, "Session
30"). The anchor is the alternating form of DAPG's augmented loss (Rajeswaran et al. 2018): the policy
gradient moves the actor, the squared error to the expert's actions on the states DAgger visited moves it
back, so it keeps the expert's behaviour wherever the returns do not keep pushing it away.
Measured (README, "Session 31"): at 5e-5 it stops the collapse (0.570, still below the DAgger start); at
1e-5 it holds the policy at its DAgger level in two seeds, losing seed 0's unanchored gain. With 2 steps a
PPO update instead of 8 (``configs/agents/ppo_finetune_anchored.yaml``, README "Session 32") it is above both
the DAgger model and the unanchored fine-tuning in four seeds of four; IQM success 0.78 over three seeds on the
100 test episodes (unanchored 0.65, expert 0.87).

With ``anchor.online_expert`` the anchor also fits the expert's actions on the fine-tuning's own states:
each training env runs the expert alongside (:class:`falter_gym.agents.labels.ExpertLabels`), the
anchor keeps the most recent ``online_capacity`` labelled rollout states (:class:`OnlineLabels`) and draws
``online_fraction`` of each minibatch from them, the rest from the dataset: DAgger's relabelling, continued
where PPO takes the policy. Measured on seed 0 (README, "Measured: expert versus learned agents"): no gain,
0.69 success on the 100 test episodes (dataset only: 0.78) and 0.720 on 200 validation worlds (0.730).
"""

from __future__ import annotations

import io
from pathlib import Path
from typing import Any

import numpy as np
import torch as th
from stable_baselines3.common.callbacks import BaseCallback

from falter_gym.agents.config import AnchorParams
from falter_gym.agents.imitate import Dataset, ModeHead, actor_latent, forward_expectile_weights, obs_tensors
from falter_gym.agents.labels import EXPERT_ACTION
from falter_gym.agents.memory import MAP_KEY
from falter_gym.agents.train import actor_frozen
from falter_gym.baselines.expert import PLAN_MODES
from falter_gym.config import atomic_write_bytes


def dataset_shapes(data: Dataset) -> dict[str, tuple[int, ...]]:
    """Per observation key, the shape of one sample of ``data``."""
    shapes = {"depth": data.depth.shape[1:], "state": data.state.shape[1:]}
    if data.map is not None:
        shapes[MAP_KEY] = data.map.shape[1:]
    return shapes


def check_dataset(data: Dataset, observation_space: object, action_space: object, path: str) -> None:
    """Refuse a dataset whose samples the policy cannot read: its keys and shapes must be the observation
    space's (a memory-map policy needs a dataset recorded with the same memory map), its actions the action
    space's shape."""
    want = {key: tuple(space.shape) for key, space in observation_space.spaces.items()}  # type: ignore[attr-defined]
    have = dataset_shapes(data)
    if have != want:
        raise ValueError(
            f"anchor.dataset {path}: its samples {have} are not this policy's observations {want}; "
            "allowed: a dataset of falter imitate with the same env and policy.memory_map / memory_trail"
        )
    allowed = tuple(action_space.shape)  # type: ignore[attr-defined]
    if data.action.shape[1:] != allowed:
        raise ValueError(f"anchor.dataset {path}: actions of shape {data.action.shape[1:]}, allowed: {allowed}")


def forward_expectile_error(mean: th.Tensor, target: th.Tensor, tau: float) -> th.Tensor:
    """Mean squared error [action units²] of ``mean`` to ``target`` ``(N, A)``, the forward command's (action 0)
    weighted ``2 tau`` where the target lies above the mean and ``2 (1 - tau)`` below it (``tau`` 0.5: the
    plain mean squared error, computed as such)."""
    sq = (mean - target) ** 2
    if tau != 0.5:
        sq = forward_expectile_weights(target, mean.detach(), tau) * sq
    return sq.mean()


class OnlineLabels:
    """A ring buffer of expert-labelled rollout states (the most recent ``capacity``): unnormalised
    observations (``depth``, ``state``, the memory image if any) with the expert's actions, read by the
    anchor as a :class:`falter_gym.agents.imitate.Dataset` (:meth:`dataset`). Its arrays are allocated
    from the first sample's shapes."""

    def __init__(self, capacity: int) -> None:
        self.capacity = capacity
        self.size = 0
        self.added = 0
        self._arrays: dict[str, np.ndarray] = {}

    def __len__(self) -> int:
        return self.size

    def add(self, obs: dict[str, np.ndarray], action: np.ndarray) -> None:
        """One labelled state: ``obs`` one env's observation (unnormalised), ``action`` (4,) the expert's."""
        sample = {**{key: np.asarray(value) for key, value in obs.items()}, "action": np.asarray(action, np.float32)}
        if not self._arrays:
            self._arrays = {key: np.zeros((self.capacity, *v.shape), v.dtype) for key, v in sample.items()}
        if set(sample) != set(self._arrays):
            raise ValueError(
                f"rollout observation keys {sorted(obs)}, expected {sorted(set(self._arrays) - {'action'})}"
            )
        i = self.added % self.capacity
        for key, value in sample.items():
            self._arrays[key][i] = value
        self.added += 1
        self.size = min(self.added, self.capacity)

    def dataset(self) -> Dataset:
        """The labelled states held (views of the buffer, in slot order)."""
        a, n = self._arrays, self.size
        return Dataset(
            depth=a["depth"][:n],
            state=a["state"][:n].astype(np.float32, copy=False),
            action=a["action"][:n],
            episode=np.zeros(n, np.int64),
            map=a[MAP_KEY][:n] if MAP_KEY in a else None,
        )


class ExpertAnchor(BaseCallback):
    """After every PPO update (at the start of the next rollout, once per update), ``params.steps``
    Adam steps on the mean squared error [action units²] (:func:`forward_expectile_error`) between the actor's
    mean action and the expert's
    on ``params.batch_size`` samples of the dataset, drawn uniformly with ``seed``; the state normalised
    with the training VecNormalize's current statistics. Updates while the actor is frozen
    (``frozen_until`` env steps: :class:`falter_gym.agents.train.CriticWarmup`) are skipped. Logs
    ``anchor/loss`` (the mean of the steps' losses) with each update. With ``params.mode_weight`` each step
    adds that weight x the cross-entropy of a :class:`falter_gym.agents.imitate.ModeHead` on the actor latent
    against the dataset's expert modes (logged as ``anchor/mode_loss``).

    With ``params.online_expert`` (the training envs wrapped in
    :class:`falter_gym.agents.labels.ExpertLabels`) every rollout step's labelled observations go into an
    :class:`OnlineLabels` buffer, and ``params.online_fraction`` of each minibatch is drawn from it (all of
    it without a dataset; steps are skipped while it is empty). Logs ``anchor/online_states``.

    Its own state (Adam's moments, the sampling RNG) is saved with each checkpoint
    (:meth:`save_state`, by :class:`falter_gym.agents.train.AtomicCheckpoint`) and restored from
    ``resume_from`` when training starts, so ``--resume`` continues the anchor where it stopped (the online
    buffer, up to a gigabyte, is not saved: a resumed run labels its states afresh)."""

    def __init__(
        self,
        data: Dataset | None,
        params: AnchorParams,
        seed: int,
        frozen_until: int = 0,
        resume_from: Path | None = None,
    ) -> None:
        super().__init__()
        if data is None and params.online_expert is None:
            raise ValueError("ExpertAnchor needs anchor.dataset or anchor.online_expert (or both)")
        self.data = data
        self.params = params
        self.online = OnlineLabels(params.online_capacity) if params.online_expert is not None else None
        self.rng = np.random.default_rng(seed)
        self.frozen_until = frozen_until
        self.resume_from = resume_from
        self.updates_seen = 0
        self.head: ModeHead | None = None
        self.mode_losses: list[float] = []

    @classmethod
    def from_file(
        cls, params: AnchorParams, seed: int, frozen_until: int = 0, resume_from: Path | None = None
    ) -> ExpertAnchor:
        """The anchor of ``params``, its dataset (if any) read from ``params.dataset``."""
        data = None
        if params.dataset is not None:
            if not Path(params.dataset).is_file():
                raise FileNotFoundError(f"anchor.dataset {params.dataset} does not exist")
            data = Dataset.load(params.dataset)
        return cls(data, params, seed, frozen_until, resume_from)

    def _on_training_start(self) -> None:
        if self.data is not None:
            check_dataset(self.data, self.model.observation_space, self.model.action_space, str(self.params.dataset))
        policy = self.model.policy
        params = list(policy.parameters())
        if self.params.mode_weight > 0:
            if self.data is None or self.data.mode is None:
                raise ValueError(
                    f"anchor.mode_weight {self.params.mode_weight}: anchor.dataset {self.params.dataset} holds no "
                    "expert modes (record them with falter imitate ... mode_weight=W); allowed: mode_weight 0"
                )
            self.head = ModeHead(policy, len(PLAN_MODES))
            params += list(self.head.parameters())
        self.optimizer = th.optim.Adam(params, lr=self.params.learning_rate)
        self.updates_seen = self.model._n_updates
        if self.resume_from is not None:
            self.load_state(self.resume_from)

    def state(self) -> dict[str, Any]:
        """What a resumed run needs to continue the anchor: the optimiser's state and the RNG's."""
        head = {"head": self.head.state_dict()} if self.head is not None else {}
        return {"optimizer": self.optimizer.state_dict(), "rng": self.rng.bit_generator.state, **head}

    def save_state(self, path: Path) -> None:
        """Write :meth:`state` to ``path`` atomically."""
        buf = io.BytesIO()
        th.save(self.state(), buf)
        atomic_write_bytes(path, buf.getvalue())

    def load_state(self, path: Path) -> None:
        try:
            saved = th.load(path, map_location=self.model.policy.device, weights_only=False)
            self.optimizer.load_state_dict(saved["optimizer"])
            self.rng.bit_generator.state = saved["rng"]
            if self.head is not None:
                self.head.load_state_dict(saved["head"])
        except Exception as err:  # noqa: BLE001
            raise ValueError(f"--resume: {path} is not an anchor state of this policy ({err})") from err

    def _sources(self) -> list[tuple[Dataset, int]]:
        """(dataset, samples drawn from it) for one minibatch: the online share from the rollouts' labels
        (all of the batch without a dataset), the rest from the dataset; none while there is nothing."""
        batch = self.params.batch_size
        online = self.online.dataset() if self.online is not None and len(self.online) else None
        if self.data is None:
            return [] if online is None else [(online, min(batch, len(online)))]
        if online is None:
            return [(self.data, min(batch, len(self.data)))]
        k = min(int(round(self.params.online_fraction * batch)), len(online))
        return [(d, n) for d, n in ((self.data, min(batch - k, len(self.data))), (online, k)) if n > 0]

    def step(self) -> float | None:
        """One anchor step; returns its action error (without the mode term; None: no labelled state yet)."""
        sources = self._sources()
        if not sources:
            return None
        policy, norm = self.model.policy, self.model.get_vec_normalize_env()
        parts, targets, modes = [], [], []
        for data, n in sources:
            idx = self.rng.integers(0, len(data), size=n)
            parts.append(obs_tensors(data, idx, norm, policy.device))
            targets.append(th.as_tensor(data.action[idx], device=policy.device))
            if self.head is not None:  # (mode_weight: the dataset is the only source)
                modes.append(th.as_tensor(data.mode[idx], dtype=th.long, device=policy.device))
        obs = {key: th.cat([part[key] for part in parts]) for key in parts[0]}
        target = th.cat(targets)
        latent = actor_latent(policy, obs)  # (SB3's get_distribution, its latent kept for the mode head)
        mean = policy._get_action_dist_from_latent(latent).distribution.mean
        loss = total = forward_expectile_error(mean, target, self.params.forward_expectile)
        if self.head is not None:
            mode_loss = th.nn.functional.cross_entropy(self.head(latent), th.cat(modes))
            self.mode_losses.append(float(mode_loss.detach()))
            total = loss + self.params.mode_weight * mode_loss
        self.optimizer.zero_grad(set_to_none=True)
        total.backward()
        th.nn.utils.clip_grad_norm_(self.optimizer.param_groups[0]["params"], self.model.max_grad_norm)
        self.optimizer.step()
        return float(loss.detach())

    def _on_rollout_start(self) -> None:
        if self.model._n_updates == self.updates_seen:
            return  # no PPO update since the last anchor (the first rollout)
        self.updates_seen = self.model._n_updates
        if self.online is not None:
            self.logger.record("anchor/online_states", len(self.online))
        if actor_frozen(self.model.num_timesteps, self.frozen_until):
            return  # (the update that just ran)
        self.model.policy.set_training_mode(True)
        self.mode_losses = []
        losses = [loss for loss in (self.step() for _ in range(self.params.steps)) if loss is not None]
        self.model.policy.set_training_mode(False)  # the rollout acts in evaluation mode
        if losses:
            self.logger.record("anchor/loss", float(np.mean(losses)))
        if self.mode_losses:
            self.logger.record("anchor/mode_loss", float(np.mean(self.mode_losses)))

    def _on_step(self) -> bool:
        if self.online is None:
            return True
        infos, dones = self.locals["infos"], self.locals["dones"]
        norm = self.model.get_vec_normalize_env()
        obs = norm.get_original_obs() if norm is not None else self.locals["new_obs"]
        for i, info in enumerate(infos):
            # An episode's end returns the next episode's first observation, labelled in the reset's info
            # (not this step's): left out, one state an episode.
            if not dones[i] and EXPERT_ACTION in info:
                self.online.add({key: value[i] for key, value in obs.items()}, info[EXPERT_ACTION])
        return True
