"""Typed configs of training, imitation and comparison runs (``configs/agents/*.yaml``,
``configs/compare/*.yaml``), with ``key=value`` overrides from the command line."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import yaml

from falter_gym import ENV_IDS
from falter_gym.config import ConfigError, build, load_preset, merge, nested, param

ALGOS = ("ppo", "sac", "td3")
VEC_ENVS = ("subproc", "inline", "grouped", "spin", "dummy")
IMITATION_METHODS = ("bc", "dagger")
#: ``loss`` values of ``falter imitate``: the likelihood the policy's actions are fitted by.
IMITATION_LOSSES = ("gaussian", "laplace", "expectile")
SPLITS = ("train", "test")
#: First seed of each split (DESIGN.md): training worlds from 0, held-out worlds from 10^6.
SPLIT_FIRST_SEED = {"train": 0, "test": 1_000_000}
SPLIT_SIZE = 1_000_000
#: Beside a run's ``config.yaml`` (which names the env and expert presets): the values they resolved to.
RESOLVED_ENV_FILE = "env.yaml"
RESOLVED_EXPERT_FILE = "expert.yaml"
#: Held-out worlds watched during training (EvalCallback) start at this offset into the test split, so
#: they never overlap the reported evaluations (``falter compare`` / ``evaluate`` start at offset 0).
TRAINING_EVAL_OFFSET = 500_000
#: Held-out worlds of the imitation's action-error validation (offset into the test split).
IMITATION_VALIDATION_OFFSET = 900_000


@dataclass(frozen=True)
class EnvSpec:
    """Which environment a run uses."""

    id: str = param("falter_gym/Rooms-v0", "registered env id", choices=tuple(ENV_IDS))
    config: str = param("default", "env preset (configs/env: easy, default, hard) or YAML path")
    overrides: dict = param({}, "EnvConfig fields overriding the preset (nested mappings)")
    max_episode_steps: int | None = param(None, "episode step limit (None: the registered one)", low=1)

    def __post_init__(self) -> None:
        if not isinstance(self.overrides, dict):
            raise ValueError(f"env.overrides must be a mapping of EnvConfig fields, got {self.overrides!r}")


#: ``policy.cnn`` values: the extractor of each image key (falter_gym.agents.networks).
CNN_KINDS = ("nature", "small")
#: The smallest memory-map side NatureCNN accepts (8x8/4, 4x4/2, 3x3/1 convolutions) [px].
MIN_MEMORY_MAP = 36


@dataclass(frozen=True)
class PolicyNet:
    """The SB3 ``MultiInputPolicy``: a CNN on each uint8 image (NatureCNN unless ``cnn``), the state vector
    flattened beside them, MLP heads."""

    features_dim: int = param(256, "output features of each image's CNN", low=8, high=2048)
    cnn: str = param(
        "nature",
        "the CNN of each image: nature (SB3's NatureCNN) or small (falter_gym.agents.networks.SmallImageCNN: "
        "a finer grid of the small depth frame and memory map)",
        choices=CNN_KINDS,
    )
    net_arch: tuple[int, ...] = param((64, 64), "hidden layers of the policy and value heads", low=1)
    frame_stack: int = param(
        1,
        "observations the policy sees at once (the newest last, zeros before the episode start; "
        "falter_gym.agents.stacking); > 1 for falter imitate only",
        low=1,
        high=16,
    )
    memory_map: int = param(
        0,
        "side [px] of the egocentric obstacle-memory image the policy reads beside the depth frame "
        "(falter_gym.agents.memory; 0: none, else >= 36, MIN_MEMORY_MAP)",
        low=0,
        high=256,
    )
    memory_trail: bool = param(
        False,
        "with memory_map: one more image channel, the copter's own flown trail, each cell the frames spent "
        "in it (falter_gym.agents.memory: where it came from, how long it has hovered)",
    )
    action_bins: int = param(
        0,
        "0: a Gaussian over the continuous action box; an odd number >= 3: each action dimension a "
        "categorical over this many evenly spaced set-points in [-1, 1] (falter_gym.agents.discrete); "
        "> 0 for falter imitate only",
        low=0,
        high=101,
    )
    lstm_hidden: int = param(
        0,
        "0: a feed-forward policy; > 0: an LSTM of this many units between the features and the actor head "
        "(sb3_contrib RecurrentPPO, MultiInputLstmPolicy; falter_gym.agents.recurrent), its state carried "
        "through the episode; > 0 for falter imitate only, with frame_stack 1",
        low=0,
        high=1024,
    )

    def __post_init__(self) -> None:
        if self.lstm_hidden and self.frame_stack > 1:
            raise ValueError(
                f"policy.lstm_hidden {self.lstm_hidden} with policy.frame_stack {self.frame_stack}: the LSTM "
                "carries the history itself; allowed: frame_stack 1 with an LSTM, or lstm_hidden 0"
            )
        if 0 < self.memory_map < MIN_MEMORY_MAP:
            raise ValueError(
                f"policy.memory_map {self.memory_map}: allowed values: 0 (none) or {MIN_MEMORY_MAP}..256 [px]"
            )
        if self.memory_trail and not self.memory_map:
            raise ValueError("policy.memory_trail: true needs policy.memory_map >= 36 (the trail is a channel of it)")
        if self.action_bins and (self.action_bins < 3 or self.action_bins % 2 == 0):
            raise ValueError(
                f"policy.action_bins {self.action_bins}: allowed values: 0 (Gaussian) or an odd number 3..101"
            )


@dataclass(frozen=True)
class OptimParams:
    """What every SB3 algorithm here shares (SB3 names and meaning)."""

    learning_rate: float = param(3e-4, "Adam learning rate", low=0.0)
    batch_size: int = param(128, "minibatch size", low=2)
    gamma: float = param(0.99, "discount", low=0.0, high=1.0)


@dataclass(frozen=True)
class PPOParams(OptimParams):
    """PPO hyper-parameters."""

    n_steps: int = param(512, "rollout steps per env per update", low=2)
    n_epochs: int = param(4, "passes over each rollout", low=1)
    gae_lambda: float = param(0.95, "GAE lambda", low=0.0, high=1.0)
    clip_range: float = param(0.2, "PPO clip range", low=0.0)
    ent_coef: float = param(0.0, "entropy bonus", low=0.0)
    vf_coef: float = param(0.5, "value loss weight", low=0.0)
    max_grad_norm: float = param(0.5, "gradient clipping norm", low=0.0)
    log_std_init: float = param(-0.5, "initial log standard deviation of the Gaussian actions")
    target_kl: float | None = param(
        None, "end an update's epochs once the approx. KL to the rollout policy exceeds 1.5x this (None: off)", low=0.0
    )


@dataclass(frozen=True)
class OffPolicyParams(OptimParams):
    """SAC / TD3 hyper-parameters."""

    buffer_size: int = param(50_000, "replay buffer transitions (each holds two depth images)", low=100)
    learning_starts: int = param(1000, "random steps before learning", low=0)
    tau: float = param(0.005, "target network Polyak factor", low=0.0, high=1.0)
    train_freq: int = param(1, "env steps between updates", low=1)
    gradient_steps: int = param(1, "gradient steps per update", low=1)


@dataclass(frozen=True)
class AnchorParams:
    """An expert anchor for PPO fine-tuning (falter_gym.agents.anchor.ExpertAnchor): after each PPO update,
    ``steps`` minibatch steps pull the actor's mean action toward the expert's actions of an imitation
    dataset (squared error), so the policy leaves the expert only where the returns keep pushing it. With
    ``online_expert`` the expert also labels the states of the fine-tuning's own rollouts (DAgger's
    relabelling, continued during PPO), and the anchor fits those too (or only those, without a dataset)."""

    dataset: str | None = param(
        None, "expert-labelled dataset (.npz written by falter imitate, e.g. runs/<name>/dataset.npz); None: off"
    )
    steps: int = param(8, "minibatch steps after each PPO update", low=1)
    batch_size: int = param(256, "samples per minibatch step", low=1)
    learning_rate: float = param(5e-5, "the anchor's own Adam learning rate", low=0.0)
    online_expert: str | None = param(
        None,
        "expert preset (configs/expert) or YAML path that labels the fine-tuning's own rollouts: each training "
        "env runs it alongside (falter_gym.agents.labels.ExpertLabels) and the anchor also fits its actions on "
        "the states the policy visits; None: off",
    )
    online_fraction: float = param(
        0.5, "with online_expert and a dataset: share of each anchor minibatch drawn from the rollouts' labels",
        low=0.0, high=1.0,
    )  # fmt: skip
    online_capacity: int = param(100_000, "with online_expert: the most recent labelled rollout states kept", low=1)
    forward_expectile: float = param(
        0.5,
        "the forward command's squared error weighted 2 x this where the expert's command exceeds the actor's mean "
        "and 2 x (1 - this) below it, as falter imitate's loss expectile (0.5: the plain squared error)",
        low=0.01, high=0.99,
    )  # fmt: skip
    mode_weight: float = param(
        0.0,
        "an auxiliary loss in each anchor step: weight of the cross-entropy of a linear classifier on the actor's "
        "latent against the dataset's expert modes (falter imitate's mode_weight; a dataset recorded with it); "
        "the classifier starts afresh and is saved with the anchor's state. 0: off",
        low=0.0,
    )

    def __post_init__(self) -> None:
        if self.mode_weight > 0 and (self.dataset is None or self.online_expert is not None):
            raise ValueError(
                f"anchor.mode_weight {self.mode_weight} fits the modes of anchor.dataset alone (dataset "
                f"{self.dataset!r}, online_expert {self.online_expert!r}): allowed: a dataset without online_expert, "
                "or mode_weight 0"
            )

    @property
    def enabled(self) -> bool:
        """Whether the anchor runs: it has a dataset, an online expert, or both."""
        return self.dataset is not None or self.online_expert is not None


@dataclass(frozen=True)
class ReplayParams:
    """Replay of hard training worlds: a share of the training resets fly again the training-split worlds
    where a policy did not succeed, read from ``falter evaluate --split train --out FILE`` (e.g. the
    DAgger model that PPO fine-tunes), so the updates see more of the situations it fails in."""

    episodes: str | None = param(
        None, "falter evaluate --split train --out JSON: its unsuccessful episodes' worlds are replayed; None: off"
    )
    fraction: float = param(0.5, "share of the training resets that replay one of those worlds", low=0.0, high=1.0)


@dataclass(frozen=True)
class TrainConfig:
    """A ``falter train`` run: the algorithm, its env, budget, evaluation and outputs."""

    name: str = param("ppo", "run name: the output goes to <runs_dir>/<name>/")
    runs_dir: str = param("runs", "parent folder of run folders")
    algo: str = param("ppo", "SB3 algorithm", choices=ALGOS)
    env: EnvSpec = nested(EnvSpec, "training and evaluation environment")
    n_envs: int = param(2, "parallel training envs", low=1, high=64)
    vec_env: str = param(
        "subproc",
        "VecEnv class for training (subproc: SB3's SubprocVecEnv; inline: env 0 in this process, stepped "
        "while the others step; grouped: the envs split over one process per CPU core, each stepping its share "
        "in turn; spin: grouped, with this process stepping the first share and both sides polling the pipe "
        "instead of sleeping; dummy: all in this process)",
        choices=VEC_ENVS,
    )
    total_timesteps: int = param(200_000, "env steps to train for (all envs together)", low=1)
    seed: int = param(0, "seed of the networks and of the training worlds", low=0, high=9)
    normalize_state: bool = param(True, "VecNormalize on the state key (never the depth image)")
    policy: PolicyNet = nested(PolicyNet, "network architecture")
    ppo: PPOParams = nested(PPOParams, "PPO hyper-parameters (algo ppo)")
    off_policy: OffPolicyParams = nested(OffPolicyParams, "SAC/TD3 hyper-parameters (algo sac, td3)")
    eval_freq: int = param(20_000, "env steps (all envs together) between evaluations (0 = none)", low=0)
    n_eval_episodes: int = param(10, "held-out episodes per evaluation (the same worlds every time)", low=1)
    checkpoint_freq: int = param(50_000, "env steps (all envs together) between checkpoints (0 = none)", low=0)
    init_from: str | None = param(None, "SB3 model .zip whose weights initialise the policy (e.g. DAgger)")
    init_log_std: float | None = param(
        None, "with init_from: reset the action log-std to this (None keeps the loaded one; BC's is wide)"
    )
    critic_warmup_steps: int = param(
        0, "env steps at the start during which only the value head learns (the actor is frozen)", low=0
    )
    anchor: AnchorParams = nested(AnchorParams, "expert anchor of the actor during PPO (algo ppo; off by default)")
    replay: ReplayParams = nested(ReplayParams, "replay of the training worlds a policy failed in (off by default)")
    progress_bar: bool = param(True, "show SB3's progress bar")
    device: str = param("cpu", "torch device", choices=("cpu", "cuda", "auto"))
    torch_threads: int = param(
        1, "torch CPU threads (1: small nets, and a busy second core stalls multi-threaded kernels)", low=1, high=64
    )

    def __post_init__(self) -> None:
        if self.algo != "ppo" and (self.init_from is not None or self.critic_warmup_steps):
            raise ValueError(f"init_from and critic_warmup_steps work with algo ppo only (got algo {self.algo!r})")
        if self.algo != "ppo" and self.anchor.enabled:
            raise ValueError(
                f"anchor.dataset and anchor.online_expert work with algo ppo only (got algo {self.algo!r}); "
                "allowed: null"
            )


@dataclass(frozen=True)
class ImitateConfig:
    """A ``falter imitate`` run: behaviour cloning or DAgger from the FALTER expert."""

    name: str = param("bc", "run name: the output goes to <runs_dir>/<name>/")
    runs_dir: str = param("runs", "parent folder of run folders")
    method: str = param(
        "bc", "bc: expert episodes only; dagger: plus rounds on the learner's states", choices=IMITATION_METHODS
    )
    env: EnvSpec = nested(EnvSpec, "environment")
    expert: str = param("default", "expert preset (configs/expert) or YAML path")
    seed: int = param(0, "seed of the network, the training worlds and the mixing", low=0, high=9)
    policy: PolicyNet = nested(PolicyNet, "network architecture (as for falter train, so PPO can fine-tune it)")
    ppo: PPOParams = nested(PPOParams, "PPO parameters of the saved model (used when it is fine-tuned)")
    expert_episodes: int = param(20, "expert episodes collected on training worlds (round 0)", low=1)
    dataset: str | None = param(None, "reuse this expert dataset (.npz) instead of collecting round 0")
    rounds: int = param(4, "DAgger rounds after round 0 (method dagger)", low=0)
    episodes_per_round: int = param(10, "learner-driven episodes per DAgger round", low=1)
    beta0: float = param(0.5, "probability of the expert acting in DAgger round 1", low=0.0, high=1.0)
    beta_decay: float = param(0.5, "beta of round r is beta0 * beta_decay^(r-1)", low=0.0, high=1.0)
    epochs: int = param(10, "passes over the aggregated dataset after each round", low=1)
    round_epochs: int | None = param(
        None,
        "passes over the aggregate after each DAgger round but the last (which takes epochs); the model "
        "carries over between rounds, so fewer passes cost less and still see old samples again; None: epochs",
        low=1,
    )
    batch_size: int = param(256, "minibatch size", low=2)
    learning_rate: float = param(3e-4, "Adam learning rate", low=0.0)
    loss: str = param(
        "gaussian",
        "the likelihood of the expert's actions that BC maximises: gaussian (the policy's own diagonal Gaussian: "
        "its mean fits the expert's conditional mean, between two of the expert's modes where one observation "
        "is followed by either) or laplace (the same mean and std read as a Laplace's location and scale: the "
        "mean fits the conditional median, the more frequent mode) or expectile (the Gaussian with the forward "
        "command's squared error weighted 2 forward_expectile where the expert's forward command exceeds the "
        "mean and 2 (1 - forward_expectile) where it falls short: the mean fits that expectile, below the "
        "conditional mean where the expert sometimes stops and sometimes flies on); continuous actions only "
        "(action_bins 0)",
        choices=IMITATION_LOSSES,
    )
    forward_expectile: float = param(
        0.25, "loss expectile: the expectile of the expert's forward command the mean fits", low=0.01, high=0.99
    )
    ent_weight: float = param(1e-3, "entropy bonus in the BC loss", low=0.0)
    seq_len: int = param(
        32,
        "policy.lstm_hidden > 0: consecutive steps of one fitted window (batch_size // seq_len windows a "
        "minibatch; falter_gym.agents.recurrent)",
        low=1,
        high=1024,
    )
    burn_in: int = param(
        16,
        "policy.lstm_hidden > 0: steps before each window that only warm the LSTM's state (no gradient)",
        low=0,
        high=1024,
    )
    augment_shift: int = param(
        0,
        "fitting only: each minibatch image (depth frame, memory map) moved by its own random offset of up to "
        "this many pixels along each axis, edges repeated (falter_gym.agents.augment, DrQ's random shift): "
        "against fitting exact pixel patterns; held-out errors and rollouts see the images unshifted; 0: off",
        low=0,
        high=8,
    )
    weight_decay: float = param(1e-4, "AdamW weight decay", low=0.0)
    select_best_epoch: bool = param(
        True,
        "keep the epoch with the lowest held-out action error, the loss's own (squared for gaussian, absolute for "
        "laplace; needs validation_episodes > 0)",
    )
    ema_decay: float = param(
        0.0,
        "exponential moving average of the policy's weights over the minibatch steps of the whole run "
        "(torch.optim.swa_utils, decay per step): the learners that fly DAgger rounds, the kept rounds, the "
        "held-out errors and model.zip use the averaged weights, the fitting goes on from its own; 0: off",
        low=0.0,
        high=0.9999,
    )
    validation_episodes: int = param(3, "held-out expert episodes for the action error", low=0)
    select_rollouts: int = param(
        0,
        "DAgger model selection by the learners' own flights: after the last round the final model flies this "
        "many more training worlds (beta 0, not fitted), and model.zip becomes the model, of those whose "
        "rollouts had beta <= select_max_beta (each round's learner and the final one), whose rollouts "
        "succeeded most (the later on a tie; all kept under rounds/). 0: the final model, none kept",
        low=0,
    )
    select_episodes: int = param(
        0,
        "DAgger model selection on held-out worlds: each learner select_rollouts would weigh (beta <= "
        "select_max_beta, and the final model) flies this many episodes of the test split from offset "
        "TRAINING_EVAL_OFFSET (500000: the worlds falter train's EvalCallback watches, never the reported ones) "
        "to the env's own step limit, and model.zip becomes the one that succeeded most (then fewer collisions, "
        "then the later model; validation.json; all kept under rounds/). Decides over select_rollouts when both "
        "are set. 0: off",
        low=0,
    )
    select_max_beta: float = param(
        0.05, "select_rollouts: only learners whose rollouts the expert flew this share of at most", low=0.0, high=1.0
    )
    max_episode_steps: int = param(450, "cap on the steps of one collected (and validation) episode", low=1)
    takeover_clearance: float | None = param(
        None,
        "DAgger rollouts (the rounds' and select_rollouts'): the expert flies instead of the learner for "
        "takeover_steps steps once the copter's guard cylinder, now or takeover_lookahead s ahead at its velocity, "
        "comes within this gap [m] of an obstacle (the world's primitives: privileged, collection only, "
        "as HG-DAgger's human who takes the controls), so that the learner's episode goes on past the collision "
        "it was heading for and the states after it are labelled too; a rollout with a takeover counts as no "
        "success (select_rollouts). None: off",
        low=0.0,
    )
    takeover_lookahead: float = param(0.5, "takeover_clearance: the look ahead at the copter's velocity [s]", low=0.0)
    takeover_steps: int = param(15, "takeover_clearance: steps the expert flies per takeover", low=1)
    clearance_weight: float = param(
        0.0,
        "a clearance-weighted BC loss: each sample's log-likelihood weighs 1 + clearance_weight x max(0, 1 - gap / "
        "clearance_band), gap [m] the least between the copter's guard cylinder and an obstacle, now or "
        "clearance_lookahead s ahead at its velocity, recorded with every collected step (the world's primitives: "
        "privileged, collection only; the dataset's gap key), so that the expert's actions beside obstacles, where "
        "an error ends the episode, count more than those in open space; the weighted mean over a minibatch. 0: off",
        low=0.0,
    )
    clearance_band: float = param(0.25, "clearance_weight: the gap [m] below which a sample weighs more", low=0.01)
    clearance_lookahead: float = param(
        0.5, "clearance_weight: the look ahead at the copter's velocity of the recorded gap [s]", low=0.0
    )
    mode_weight: float = param(
        0.0,
        "an auxiliary loss: weight of the cross-entropy of a linear classifier on the actor's latent against the "
        "mode each expert frame ended in (falter_gym.baselines.expert.PLAN_MODES, recorded with every collected "
        "step: the dataset's mode key), so that the latent the action mean is linear in tells the expert's "
        "stop, climb and back-off states from its flying ones; the classifier is not saved. Feed-forward "
        "policies only. 0: off",
        low=0.0,
    )
    device: str = param("cpu", "torch device", choices=("cpu", "cuda", "auto"))
    torch_threads: int = param(1, "torch CPU threads", low=1, high=64)
    channels_last: bool = param(
        True,
        "fit with the conv weights in channels-last memory layout (oneDNN's faster convolution backward on "
        "CPU: benchmarks/imitation_speed.py); the saved model is laid out as ever",
    )

    def __post_init__(self) -> None:
        if self.loss != "gaussian" and self.policy.action_bins:
            raise ValueError(
                f"loss {self.loss} fits continuous actions; policy.action_bins {self.policy.action_bins} makes them "
                "categorical: allowed: loss gaussian (the categoricals' own likelihood) or action_bins 0"
            )
        if self.mode_weight > 0 and self.policy.lstm_hidden:
            raise ValueError(
                f"mode_weight {self.mode_weight} fits a feed-forward actor's latent; policy.lstm_hidden "
                f"{self.policy.lstm_hidden} makes it recurrent: allowed: mode_weight 0 or lstm_hidden 0"
            )
        for key in ("select_rollouts", "select_episodes"):
            if getattr(self, key) and (self.method != "dagger" or not self.rounds):
                raise ValueError(
                    f"{key} {getattr(self, key)} needs method dagger with rounds >= 1 (got method "
                    f"{self.method!r}, rounds {self.rounds}); allowed: 0 for bc"
                )


@dataclass(frozen=True)
class PolicyEntry:
    """One policy in a comparison."""

    name: str = param("expert", "row label")
    policy: str = param("expert", "expert, expert:<preset>, random, or a path to an SB3 model .zip")
    other_seeds: tuple[str, ...] = param(
        (), "models of the same config trained with other seeds: adds IQM with stratified-bootstrap CIs"
    )


@dataclass(frozen=True)
class CompareConfig:
    """A ``falter compare`` run: policies on the same held-out episodes, reports and plots."""

    name: str = param("compare", "output folder name under out_dir")
    out_dir: str = param("runs", "parent folder of the report")
    env: EnvSpec = nested(EnvSpec, "environment")
    split: str = param("test", "seed split of the episodes", choices=SPLITS)
    episodes: int = param(20, "episodes per policy", low=1)
    offset: int = param(0, "skip this many seeds of the split", low=0)
    policies: tuple[PolicyEntry, ...] = param(
        (PolicyEntry("expert", "expert"), PolicyEntry("random", "random")), "policies to compare"
    )
    training_runs: tuple[str, ...] = param((), "run folders whose learning curves are plotted")
    workers: int = param(2, "evaluation processes", low=1, high=64)
    videos: bool = param(True, "save the first episode of every policy as an MP4")
    trajectory_episodes: int = param(4, "episodes drawn top-down with every policy's trajectory", low=0)
    bootstrap_samples: int = param(2000, "bootstrap resamples of the confidence intervals", low=100)
    seed: int = param(0, "seed of the random policy and of the bootstrap", low=0)

    def __post_init__(self) -> None:
        names = [p.name for p in self.policies]
        if len(set(names)) != len(names) or not names:
            raise ValueError(f"policies need distinct names, got {names}")


def parse_overrides(items: Sequence[str]) -> dict[str, Any]:
    """``["ppo.n_steps=256", "env.config=easy"]`` -> nested mapping; values parsed as YAML scalars."""
    out: dict[str, Any] = {}
    for item in items:
        key, sep, raw = item.partition("=")
        if not sep or not key:
            raise ConfigError(f"override {item!r} must look like key=value (e.g. total_timesteps=1000)")
        node = out
        *parents, leaf = key.split(".")
        for p in parents:
            node = node.setdefault(p, {})
        node[leaf] = yaml.safe_load(raw)
    return out


def load_run_config(cls: type, name_or_path: str, group: str, overrides: Sequence[str] | Mapping[str, Any] = ()) -> Any:
    """A preset of ``configs/<group>/`` or YAML path, merged with overrides, validated as ``cls``."""
    data = load_preset(name_or_path, group)
    extra = parse_overrides(overrides) if not isinstance(overrides, Mapping) else dict(overrides)
    return build(cls, merge(data, extra))
