"""``falter train``: SB3 PPO / SAC / TD3 on falter_gym with held-out evaluation, checkpoints, TensorBoard
and CSV logs, ``--resume`` and initialisation from an imitation model; one run folder per run::

    runs/<name>/config.yaml            the resolved config (``falter train runs/<name>/config.yaml`` reruns it)
    runs/<name>/model.zip              the final model, with model_vecnormalize.pkl (state statistics)
    runs/<name>/checkpoints/           rl_model_<N>_steps.zip + rl_model_vecnormalize_<N>_steps.pkl
    runs/<name>/evaluations.npz        EvalCallback's held-out results (timesteps, rewards, successes)
    runs/<name>/progress.csv, events.* the SB3 logger's CSV and TensorBoard output
    runs/<name>/best/best_model.zip    the best held-out evaluation
    runs/<name>/train_summary.json     timesteps, wall time, main-process CPU time

With ``anchor.dataset`` an :class:`falter_gym.agents.anchor.ExpertAnchor` pulls the actor toward the expert's
actions of an imitation dataset after each PPO update; with ``anchor.online_expert`` also (or only) toward the
actions that expert gives on the rollouts' own states (``runs/<name>/expert.yaml``: its resolved preset).
"""

from __future__ import annotations

import json
import os
import re
import time
import warnings
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import torch as th
from sb3_contrib import RecurrentPPO
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback, CallbackList, CheckpointCallback, EvalCallback
from stable_baselines3.common.logger import configure
from stable_baselines3.common.vec_env import VecEnv, VecNormalize

from falter_gym.agents.config import RESOLVED_ENV_FILE, RESOLVED_EXPERT_FILE, TRAINING_EVAL_OFFSET, TrainConfig
from falter_gym.agents.envs import make_vec_env, replay_seeds, save_resolved_env
from falter_gym.agents.networks import DictExtractor
from falter_gym.agents.policies import ALGO_CLASSES, detect_algo, load_normalizer, vecnormalize_path
from falter_gym.baselines.expert import load_expert_config
from falter_gym.config import ConfigError, atomic_write_text, save_yaml, to_dict

if TYPE_CHECKING:
    from falter_gym.agents.anchor import ExpertAnchor

#: Training worlds of run seed ``s`` start at seed ``s * TRAIN_SEED_STRIDE`` of the training split.
TRAIN_SEED_STRIDE = 100_000
_CHECKPOINT = re.compile(r"rl_model_(\d+)_steps\.zip$")


def save_model(model: BaseAlgorithm, path: Path) -> None:
    """``model.save`` to a temporary file, then rename: a reader never sees a half-written zip."""
    tmp = path.with_name(f".{path.stem}.tmp.zip")
    model.save(tmp)
    os.replace(tmp, path)


def save_normalizer(norm: VecNormalize, path: Path) -> None:
    tmp = path.with_name(f".{path.name}.tmp")
    norm.save(str(tmp))
    os.replace(tmp, path)


def _checkpoint_sibling(checkpoint: Path, kind: str, extension: str) -> Path:
    """``rl_model_<kind>_<N>_steps.<extension>`` beside checkpoint ``rl_model_<N>_steps.zip`` (the naming of
    SB3's ``rl_model_vecnormalize_<N>_steps.pkl``)."""
    m = _CHECKPOINT.search(checkpoint.name)
    if m is None:
        raise ValueError(f"{checkpoint} is not a checkpoint rl_model_<N>_steps.zip")
    return checkpoint.with_name(f"rl_model_{kind}_{m.group(1)}_steps.{extension}")


def seeds_state_path(checkpoint: Path) -> Path:
    """Where checkpoint ``rl_model_<N>_steps.zip`` records how many worlds each training env had begun
    (:meth:`falter_gym.agents.envs.SplitSeeds.resets_done`, a JSON list): ``rl_model_seeds_<N>_steps.json``."""
    return _checkpoint_sibling(checkpoint, "seeds", "json")


def anchor_state_path(checkpoint: Path) -> Path:
    """Where the expert anchor's state of checkpoint ``rl_model_<N>_steps.zip`` is saved:
    ``rl_model_anchor_<N>_steps.pt``."""
    return _checkpoint_sibling(checkpoint, "anchor", "pt")


class AtomicCheckpoint(CheckpointCallback):
    """SB3's CheckpointCallback, written atomically (statistics and the expert anchor's state first, then
    the model zip that marks a complete checkpoint)."""

    def __init__(self, *args: Any, anchor: ExpertAnchor | None = None, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.anchor = anchor

    def _on_step(self) -> bool:
        if self.n_calls % self.save_freq == 0:
            norm = self.model.get_vec_normalize_env()
            if self.save_vecnormalize and norm is not None:
                save_normalizer(norm, Path(self._checkpoint_path("vecnormalize_", extension="pkl")))
            model_path = Path(self._checkpoint_path(extension="zip"))
            if self.anchor is not None:
                self.anchor.save_state(anchor_state_path(model_path))
            resets = self.training_env.env_method("resets_done")
            atomic_write_text(seeds_state_path(model_path), json.dumps([int(n) for n in resets]))
            save_model(self.model, model_path)
        return True


def actor_frozen(num_timesteps: int, warmup_steps: int) -> bool:
    """Whether :class:`CriticWarmup` of ``warmup_steps`` env steps freezes the actor for the PPO update
    after ``num_timesteps`` env steps (every update up to and including the one at ``warmup_steps``)."""
    return num_timesteps <= warmup_steps


class CriticWarmup(BaseCallback):
    """Freeze the actor (action head, log-std, policy MLP and the shared features) for the first
    ``steps`` env steps, so PPO fine-tuning an imitation policy first fits a value function to it
    instead of following the advantages of a random critic."""

    def __init__(self, steps: int) -> None:
        super().__init__()
        self.steps = steps

    def _actor_parameters(self) -> list[th.nn.Parameter]:
        p = self.model.policy
        modules = [p.action_net, p.mlp_extractor.policy_net, p.pi_features_extractor]
        return [p.log_std, *(q for m in modules for q in m.parameters())]

    def _set(self, trainable: bool) -> None:
        for q in self._actor_parameters():
            q.requires_grad_(trainable)

    def _on_training_start(self) -> None:
        self._set(not actor_frozen(self.model.num_timesteps, self.steps))

    def _on_rollout_end(self) -> None:  # before each update: the updates of the first ``steps`` steps skip the actor
        self._set(not actor_frozen(self.model.num_timesteps, self.steps))

    def _on_step(self) -> bool:
        return True


class SaveNormalizerOnBest(BaseCallback):
    """Called by EvalCallback on a new best model: saves the state statistics beside ``best_model.zip``
    (without them the best model cannot be evaluated)."""

    def __init__(self, path: Path) -> None:
        super().__init__()
        self.path = path

    def _on_step(self) -> bool:
        norm = self.model.get_vec_normalize_env()
        if norm is not None:
            save_normalizer(norm, self.path)
        return True


class HeldOutEval(EvalCallback):
    """EvalCallback on the same held-out worlds every time (the eval env's seeds restart), keeping the
    evaluations of an earlier part of a resumed run."""

    def __init__(self, *args: Any, previous: Path | None = None, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        if previous is not None and previous.is_file():
            with np.load(previous) as old:
                self.evaluations_timesteps = old["timesteps"].tolist()
                self.evaluations_results = old["results"].tolist()
                self.evaluations_length = old["ep_lengths"].tolist()
                if "successes" in old:
                    self.evaluations_successes = old["successes"].tolist()

    def _on_step(self) -> bool:
        if self.eval_freq > 0 and self.n_calls % self.eval_freq == 0:
            self.eval_env.env_method("restart")
        return super()._on_step()


def latest_checkpoint(folder: Path) -> Path | None:
    """The checkpoint zip with the most steps in ``folder``, if any."""
    found = [(int(m.group(1)), p) for p in folder.glob("rl_model_*_steps.zip") if (m := _CHECKPOINT.search(p.name))]
    return max(found)[1] if found else None


def build_model(cfg: TrainConfig, venv: VecEnv) -> BaseAlgorithm:
    """A fresh SB3 model of ``cfg.algo`` with the configured networks and hyper-parameters."""
    policy_kwargs: dict[str, Any] = {
        "features_extractor_kwargs": {"cnn_output_dim": cfg.policy.features_dim},
        "net_arch": list(cfg.policy.net_arch),
    }
    if cfg.policy.cnn != "nature":  # (NatureCNN models keep SB3's own CombinedExtractor)
        policy_kwargs["features_extractor_class"] = DictExtractor
        policy_kwargs["features_extractor_kwargs"]["cnn"] = cfg.policy.cnn
    common = {"policy": "MultiInputPolicy", "env": venv, "seed": cfg.seed, "device": cfg.device, "verbose": 0}
    params = to_dict(cfg.ppo if cfg.algo == "ppo" else cfg.off_policy)  # SB3's own argument names
    if cfg.algo == "ppo":
        policy_kwargs["log_std_init"] = params.pop("log_std_init")
    if cfg.policy.lstm_hidden:  # (imitation's PPO) sb3_contrib's, an LSTM before the actor head only
        policy_kwargs |= {"lstm_hidden_size": cfg.policy.lstm_hidden, "enable_critic_lstm": False}
        return RecurrentPPO(**params, policy_kwargs=policy_kwargs, **common | {"policy": "MultiInputLstmPolicy"})
    return ALGO_CLASSES[cfg.algo](**params, policy_kwargs=policy_kwargs, **common)


def _wrap_normalizer(cfg: TrainConfig, venv: VecEnv, training: bool) -> VecEnv:
    if not cfg.normalize_state:
        return venv
    return VecNormalize(venv, training=training, norm_obs=True, norm_reward=training, norm_obs_keys=["state"])


def run_folder(cfg: TrainConfig) -> Path:
    return Path(cfg.runs_dir) / cfg.name


def train(cfg: TrainConfig, resume: bool = False) -> Path:
    """Train per ``cfg``; returns the final model's path. ``resume`` continues from the run folder's
    latest checkpoint up to ``total_timesteps``."""
    if cfg.policy.frame_stack > 1:
        raise ConfigError("policy.frame_stack > 1 is supported by falter imitate only (allowed here: 1)")
    if cfg.policy.action_bins:
        raise ConfigError("policy.action_bins > 0 is supported by falter imitate only (allowed here: 0)")
    if cfg.policy.lstm_hidden:
        raise ConfigError("policy.lstm_hidden > 0 is supported by falter imitate only (allowed here: 0)")
    out = run_folder(cfg)
    checkpoint = latest_checkpoint(out / "checkpoints") if resume else None
    if resume and checkpoint is None:
        raise FileNotFoundError(f"--resume: no checkpoint rl_model_<N>_steps.zip in {out / 'checkpoints'}")
    if not resume and (out / "model.zip").exists():
        raise FileExistsError(f"{out} already holds a trained model; pick another name= or pass --resume")
    out.mkdir(parents=True, exist_ok=True)
    save_yaml(cfg, out / "config.yaml")
    save_resolved_env(cfg.env, out / RESOLVED_ENV_FILE)
    th.set_num_threads(cfg.torch_threads)
    summary_path = out / "train_summary.json"
    previous = json.loads(summary_path.read_text()) if resume and summary_path.exists() else {}

    mm = {"memory_map": cfg.policy.memory_map, "memory_trail": cfg.policy.memory_trail}
    replay = replay_seeds(cfg.replay, cfg.env) if cfg.replay.episodes is not None else ()
    if cfg.anchor.online_expert is not None:  # saved beside the config, as falter imitate saves its expert
        try:
            save_yaml(load_expert_config(cfg.anchor.online_expert), out / RESOLVED_EXPERT_FILE)
        except ConfigError as err:
            raise ConfigError(f"anchor.online_expert: {err}") from err
    venv = make_vec_env(
        cfg.env, cfg.n_envs, "train", cfg.seed * TRAIN_SEED_STRIDE, cfg.vec_env, **mm,
        replay=replay, replay_fraction=cfg.replay.fraction, expert_labels=cfg.anchor.online_expert,
    )  # fmt: skip
    eval_env = make_vec_env(cfg.env, 1, "test", TRAINING_EVAL_OFFSET, "dummy", cycle=cfg.n_eval_episodes, **mm)
    eval_env = _wrap_normalizer(cfg, eval_env, training=False)
    if checkpoint is not None:
        stats = vecnormalize_path(checkpoint)
        venv = VecNormalize.load(str(stats), venv) if cfg.normalize_state else venv
        model = ALGO_CLASSES[detect_algo(checkpoint)].load(checkpoint, env=venv, device=cfg.device)
        _continue_world_sequence(venv, seeds_state_path(checkpoint))
    else:
        venv = _wrap_normalizer(cfg, venv, training=True)
        model = build_model(cfg, venv)
        if cfg.init_from is not None:
            init_from_model(model, venv, Path(cfg.init_from))
            if cfg.init_log_std is not None:
                with th.no_grad():
                    model.policy.log_std.fill_(cfg.init_log_std)
    if resume and (out / "progress.csv").exists():  # SB3's CSV logger truncates: keep the earlier part
        parts = len(list(out.glob("progress.*.csv")))
        os.replace(out / "progress.csv", out / f"progress.{parts}.csv")
    model.set_logger(configure(str(out), ["csv", "tensorboard"]))

    callbacks: list[BaseCallback] = []
    if cfg.critic_warmup_steps and cfg.algo == "ppo":
        callbacks.append(CriticWarmup(cfg.critic_warmup_steps))
    anchor = None
    if cfg.anchor.enabled:
        from falter_gym.agents.anchor import ExpertAnchor  # (it reads imitate's datasets; imitate imports train)

        saved = anchor_state_path(checkpoint) if checkpoint is not None else None
        if saved is not None and not saved.is_file():
            warnings.warn(
                f"--resume: no anchor state {saved.name}; the expert anchor's optimiser restarts", stacklevel=2
            )
            saved = None
        anchor = ExpertAnchor.from_file(cfg.anchor, cfg.seed, frozen_until=cfg.critic_warmup_steps, resume_from=saved)
        callbacks.append(anchor)
    if cfg.checkpoint_freq:
        callbacks.append(
            AtomicCheckpoint(
                max(cfg.checkpoint_freq // cfg.n_envs, 1),
                str(out / "checkpoints"),
                save_vecnormalize=True,
                anchor=anchor,
            )
        )
    if cfg.eval_freq:
        callbacks.append(
            HeldOutEval(
                eval_env,
                n_eval_episodes=cfg.n_eval_episodes,
                eval_freq=max(cfg.eval_freq // cfg.n_envs, 1),
                log_path=str(out),
                best_model_save_path=str(out / "best"),
                callback_on_new_best=SaveNormalizerOnBest(out / "best" / "best_model_vecnormalize.pkl"),
                verbose=0,
                previous=out / "evaluations.npz" if resume else None,
            )
        )
    remaining = cfg.total_timesteps - model.num_timesteps
    wall0, cpu0 = time.perf_counter(), time.process_time()
    if remaining > 0:
        model.learn(
            remaining,
            callback=CallbackList(callbacks),
            reset_num_timesteps=checkpoint is None,
            progress_bar=cfg.progress_bar,
            tb_log_name="tb",
        )
    norm = model.get_vec_normalize_env()
    if norm is not None:
        save_normalizer(norm, out / "model_vecnormalize.pkl")
    save_model(model, out / "model.zip")
    venv.close()
    eval_env.close()
    wall, cpu = time.perf_counter() - wall0, time.process_time() - cpu0
    summary = {
        "algo": cfg.algo,
        "timesteps": int(model.num_timesteps),
        "wall_time_s": previous.get("wall_time_s", 0.0) + wall,
        # The main process only (forkserver env workers are not its children, so getrusage misses them).
        "main_process_cpu_time_s": previous.get("main_process_cpu_time_s", 0.0) + cpu,
        "init_from": cfg.init_from,
        "init_wall_time_s": previous.get("init_wall_time_s", _init_wall_time(cfg.init_from)),
        "resumed": bool(resume) or previous.get("resumed", False),
        "replay_worlds": len(replay),
    }
    atomic_write_text(summary_path, json.dumps(summary, indent=2))
    return out / "model.zip"


def _continue_world_sequence(venv: VecEnv, saved: Path) -> None:
    """Set each training env's place in its world sequence to where the checkpoint's run had got
    (``saved``: :func:`seeds_state_path`), so a resumed run flies new worlds; without the file (a
    checkpoint written before session 42) warn that the envs start their sequences again."""
    if not saved.is_file():
        warnings.warn(
            f"--resume: no world-sequence state {saved.name}; the training envs start their world sequences again",
            stacklevel=3,
        )
        return
    resets = json.loads(saved.read_text())
    if not isinstance(resets, list) or len(resets) != venv.num_envs:
        raise ConfigError(
            f"--resume: {saved} holds {resets!r}, not one count per training env; n_envs is {venv.num_envs}"
        )
    for i, n in enumerate(resets):
        venv.env_method("continue_after", int(n), indices=[i])


def _init_wall_time(init_from: str | None) -> float:
    """Training wall time [s] of the model a run was initialised from (its run folder's summary)."""
    if init_from is None:
        return 0.0
    summary = Path(init_from).with_name("train_summary.json")
    if not summary.is_file():
        return 0.0
    data = json.loads(summary.read_text())
    return float(data.get("wall_time_s", 0.0)) + float(data.get("init_wall_time_s", 0.0))


def init_from_model(model: BaseAlgorithm, venv: VecEnv, path: Path) -> None:
    """Copy the policy weights of ``path`` (an SB3 zip from ``falter imitate`` or ``falter train``) into
    ``model``, and its state statistics into the VecNormalize wrapper."""
    detect_algo(path)  # a clear error for a missing or foreign file
    try:
        model.set_parameters(str(path), exact_match=True, device=model.device)
    except Exception as err:  # noqa: BLE001
        raise ValueError(f"init_from {path}: its networks do not match this config's policy ({err})") from err
    stats = load_normalizer(vecnormalize_path(path))
    if stats is not None and isinstance(venv, VecNormalize):
        venv.obs_rms = stats.obs_rms
