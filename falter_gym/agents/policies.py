"""Every policy that can be evaluated, behind SB3's ``predict(obs, state, episode_start, deterministic)``:
the FALTER expert, a uniform random policy, and SB3 models saved by ``falter train`` / ``falter imitate``
(with the ``VecNormalize`` statistics of their ``state`` key saved beside them)."""

from __future__ import annotations

import pickle
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import gymnasium as gym
import numpy as np
from sb3_contrib import RecurrentPPO
from stable_baselines3 import PPO, SAC, TD3
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.save_util import load_from_zip_file
from stable_baselines3.common.vec_env import VecNormalize

from falter_gym.agents.discrete import bins_of, from_bins, space_bins
from falter_gym.agents.memory import MAP_KEY, MapMemory, MemoryMapper, has_trail
from falter_gym.agents.stacking import FrameStack, stack_factor

ALGO_CLASSES: dict[str, type[BaseAlgorithm]] = {"ppo": PPO, "sac": SAC, "td3": TD3, "recurrent_ppo": RecurrentPPO}
#: Policy-class modules of the SB3 algorithms ``falter`` trains (PPO's lives in ``common.policies``;
#: ``recurrent_ppo``: sb3_contrib's PPO with an LSTM, which ``falter imitate`` fits with ``policy.lstm_hidden``).
_POLICY_MODULES = {
    "stable_baselines3.common.policies": "ppo",
    "stable_baselines3.sac.policies": "sac",
    "stable_baselines3.td3.policies": "td3",
    "sb3_contrib.common.recurrent.policies": "recurrent_ppo",
}


class ModelFileError(ValueError):
    """A model file that does not exist, is not an SB3 zip, or does not fit the environment."""


class Policy(Protocol):
    """What the evaluator needs: SB3's ``predict``."""

    def predict(
        self,
        observation: dict[str, np.ndarray],
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]: ...


class RandomPolicy:
    """Uniform random actions in the action box; :meth:`seed` makes an episode reproducible."""

    def __init__(self, action_space: gym.spaces.Box, seed: int = 0) -> None:
        self.action_space = action_space
        self.rng = np.random.default_rng(seed)

    def seed(self, seed: int) -> None:
        self.rng = np.random.default_rng(seed)

    def predict(
        self,
        observation: dict[str, np.ndarray],
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        batch = np.asarray(observation["state"]).shape[:-1]
        low, high = self.action_space.low, self.action_space.high
        return self.rng.uniform(low, high, size=batch + low.shape).astype(np.float32), None


def vecnormalize_path(model_path: str | Path) -> Path:
    """Where the ``state`` statistics of a model are saved: ``<stem>_vecnormalize.pkl`` beside it,
    or SB3 CheckpointCallback's ``<prefix>_vecnormalize_<N>_steps.pkl`` for ``<prefix>_<N>_steps.zip``."""
    path = Path(model_path)
    stem = path.stem
    if stem.endswith("_steps"):
        prefix, _, rest = stem.rpartition("_")[0].rpartition("_")
        return path.with_name(f"{prefix}_vecnormalize_{rest}_steps.pkl")
    return path.with_name(f"{stem}_vecnormalize.pkl")


def load_normalizer(path: str | Path) -> VecNormalize | None:
    """The pickled ``VecNormalize`` of a model (without its venv), or ``None`` if there is none."""
    path = Path(path)
    if not path.is_file():
        return None
    try:
        with path.open("rb") as fh:
            norm = pickle.load(fh)
    except Exception as err:  # noqa: BLE001  (any unpickling failure means a broken file)
        raise ModelFileError(f"{path}: not a readable VecNormalize pickle ({type(err).__name__}: {err})") from err
    if not isinstance(norm, VecNormalize):
        raise ModelFileError(f"{path}: expected a pickled VecNormalize, got {type(norm).__name__}")
    norm.training = False
    return norm


def detect_algo(path: str | Path) -> str:
    """``ppo``, ``sac`` or ``td3`` from an SB3 model zip; :class:`ModelFileError` for anything else."""
    path = Path(path)
    if not path.is_file():
        raise ModelFileError(f"model file {path} does not exist")
    if not zipfile.is_zipfile(path):
        raise ModelFileError(f"{path} is not an SB3 model (.zip written by model.save); got another file type")
    try:
        data, _, _ = load_from_zip_file(path, device="cpu", load_data=True, print_system_info=False)
    except Exception as err:  # noqa: BLE001
        raise ModelFileError(f"{path}: unreadable SB3 model zip ({type(err).__name__}: {err})") from err
    if not data or "policy_class" not in data:
        raise ModelFileError(f"{path}: a zip file, but not an SB3 model (no 'data' entry with a policy class)")
    module = getattr(data["policy_class"], "__module__", "")
    if module not in _POLICY_MODULES:
        raise ModelFileError(
            f"{path}: policy class {module}.{getattr(data['policy_class'], '__name__', '?')} is not one of "
            f"falter's algorithms ({', '.join(ALGO_CLASSES)})"
        )
    return _POLICY_MODULES[module]


@dataclass
class PolicyCarry:
    """The recurrent ``state`` that :meth:`SB3Policy.predict` returns for a policy with a frame stack or
    a memory map: the stack of the last observations and the per-env obstacle memories."""

    stack: FrameStack | None = None
    memories: list[MapMemory] | None = None
    lstm: tuple[np.ndarray, np.ndarray] | None = None
    """A recurrent model's own (hidden, cell) LSTM state, as its ``predict`` returns it."""


class SB3Policy:
    """An SB3 model plus the ``VecNormalize`` statistics of its ``state`` key, applied before ``predict``;
    with ``frame_stack`` > 1 it stacks observations, with a ``mapper`` it adds the memory image
    (:mod:`falter_gym.agents.memory`), both kept in the recurrent state (:class:`PolicyCarry`), unless the
    observation holds the image already (under ``map``: then that one, and no memory of its own); with
    ``action_bins`` it maps the model's bins to the env's continuous set-points
    (:mod:`falter_gym.agents.discrete`). A recurrent model (sb3_contrib's ``RecurrentPPO``,
    :mod:`falter_gym.agents.recurrent`) keeps its LSTM state there too (zero at an episode start)."""

    def __init__(
        self,
        model: BaseAlgorithm,
        normalizer: VecNormalize | None,
        path: Path | None = None,
        frame_stack: int = 1,
        mapper: MemoryMapper | None = None,
        action_bins: int = 0,
    ) -> None:
        self.model, self.normalizer, self.path = model, normalizer, path
        self.action_bins = action_bins
        """Set-points per action dimension of a binned model; 0 for a model acting in the env's box."""
        self.frame_stack = frame_stack
        """Observations the model sees at once (:mod:`falter_gym.agents.stacking`); kept in ``state``."""
        self.mapper = mapper
        """A :class:`falter_gym.agents.memory.MemoryMapper` when the model reads a memory image, else None."""

    @classmethod
    def load(cls, path: str | Path, env: gym.Env | None = None) -> SB3Policy:
        """Load ``path`` (``.zip``), checking its spaces against ``env``'s."""
        path = Path(path)
        algo = detect_algo(path)
        try:
            model = ALGO_CLASSES[algo].load(path, device="cpu")
        except Exception as err:  # noqa: BLE001
            raise ModelFileError(
                f"{path}: SB3 could not load it as {algo.upper()} ({type(err).__name__}: {err})"
            ) from err
        k, mapper, bins = 1, None, space_bins(model.action_space)  # without an env to check against
        if env is not None:
            bins = bins_of(model.action_space, env.action_space)
            if bins is None:
                raise ModelFileError(
                    f"{path}: the model's action_space {model.action_space} does not match the env's {env.action_space} "
                    "(nor binned set-points of it)"
                )
            space = model.observation_space
            if isinstance(space, gym.spaces.Dict) and MAP_KEY in space.spaces:
                try:
                    trail = has_trail(space[MAP_KEY])
                except ValueError as err:
                    raise ModelFileError(f"{path}: {err}") from err
                mapper = MemoryMapper.from_env(env, int(space[MAP_KEY].shape[-1]), trail)
                if space[MAP_KEY] != mapper.space():
                    raise ModelFileError(
                        f"{path}: the model's memory map {space[MAP_KEY]} does not fit the expert's memory "
                        f"({mapper.space()})"
                    )
                space = gym.spaces.Dict({key: v for key, v in space.spaces.items() if key != MAP_KEY})
            found = stack_factor(space, env.observation_space)
            if found is None:
                raise ModelFileError(
                    f"{path}: the model's observation_space {model.observation_space} does not match the env's "
                    f"{env.observation_space} (nor k stacked copies of it, nor it plus a memory map)"
                )
            k = found
        return cls(model, load_normalizer(vecnormalize_path(path)), path, k, mapper, bins or 0)

    def predict(
        self,
        observation: dict[str, np.ndarray],
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        action, carry = self._predict(observation, state, episode_start, deterministic)
        return (from_bins(action, self.action_bins) if self.action_bins else action), carry

    def _predict(
        self, observation: dict[str, np.ndarray], state: Any, episode_start: np.ndarray | None, deterministic: bool
    ) -> tuple[np.ndarray, Any]:
        """The model's own action (bins for a binned model) and the recurrent state."""
        obs = self.normalizer.normalize_obs(observation) if self.normalizer is not None else observation
        if self.frame_stack == 1 and self.mapper is None:
            return self.model.predict(obs, state=state, episode_start=episode_start, deterministic=deterministic)
        single = np.ndim(obs["state"]) == 1
        depth, vec = (obs["depth"][None], obs["state"][None]) if single else (obs["depth"], obs["state"])
        if isinstance(state, PolicyCarry):
            carry = state
            start = np.zeros(len(vec), bool) if episode_start is None else np.asarray(episode_start, bool)
        else:  # a new carry: every env starts an episode
            carry = PolicyCarry()
            if self.frame_stack > 1:
                carry.stack = FrameStack(self.frame_stack, len(vec), depth.shape[1:], vec.shape[1])
            start = np.ones(len(vec), bool)
        model_obs = carry.stack.push(depth, vec, start) if carry.stack is not None else {"depth": depth, "state": vec}
        if self.mapper is not None and MAP_KEY in observation:  # rendered by the caller (imitation's collection)
            model_obs[MAP_KEY] = np.asarray(observation[MAP_KEY])[None] if single else np.asarray(observation[MAP_KEY])
        elif self.mapper is not None:  # the memory is built from the raw (unnormalised) observation
            raw = np.asarray(observation["state"])
            raw_depth = np.asarray(observation["depth"])
            if single:
                raw, raw_depth = raw[None], raw_depth[None]
            model_obs[MAP_KEY], carry.memories = self.mapper.push(raw_depth, raw, start, carry.memories)
        if single:
            model_obs = {key: v[0] for key, v in model_obs.items()}
        action, lstm = self.model.predict(
            model_obs, state=carry.lstm, episode_start=start, deterministic=deterministic
        )  # (a feed-forward model ignores the state and returns None)
        carry.lstm = lstm
        return action, carry


#: Policy spec prefix of an :class:`EnsemblePolicy`: ``ensemble:A.zip,B.zip``.
ENSEMBLE_PREFIX = "ensemble:"


class EnsemblePolicy:
    """The mean action of several saved models (say, the training seeds of one config), each fed the
    same observation; the recurrent ``state`` is the tuple of the members' states."""

    def __init__(self, members: list[SB3Policy]) -> None:
        if len(members) < 2:
            raise ValueError(f"EnsemblePolicy needs at least 2 models, got {len(members)}")
        self.members = members

    def predict(
        self,
        observation: dict[str, np.ndarray],
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        states = state if isinstance(state, tuple) and len(state) == len(self.members) else (None,) * len(self.members)
        outs = [m.predict(observation, s, episode_start, deterministic) for m, s in zip(self.members, states)]
        actions = np.mean([np.asarray(a, np.float64) for a, _ in outs], axis=0).astype(np.float32)
        return actions, tuple(s for _, s in outs)


def ensemble_paths(spec: str) -> list[str]:
    """The model paths of an ``ensemble:A.zip,B.zip[,...]`` policy spec (at least two)."""
    paths = [p.strip() for p in spec.removeprefix(ENSEMBLE_PREFIX).split(",") if p.strip()]
    if len(paths) < 2:
        raise ModelFileError(f"policy {spec!r}: an ensemble needs at least 2 model paths: ensemble:A.zip,B.zip")
    return paths


def load_policy(spec: str, env: gym.Env, seed: int = 0) -> Policy:
    """``expert`` / ``expert:<preset>`` (configs/expert), ``random``, a path to an SB3 ``.zip``, or
    ``ensemble:A.zip,B.zip[,...]`` (:class:`EnsemblePolicy`: the models' mean action)."""
    if spec.startswith(ENSEMBLE_PREFIX):
        return EnsemblePolicy([SB3Policy.load(path, env) for path in ensemble_paths(spec)])
    if spec == "random":
        return RandomPolicy(env.action_space, seed)
    if spec == "expert" or spec.startswith("expert:"):
        from falter_gym.baselines import FalterExpert

        return FalterExpert.from_env(env, spec.partition(":")[2] or "default")
    if spec.endswith(".zip") or Path(spec).exists():
        return SB3Policy.load(spec, env)
    raise ModelFileError(
        f"policy {spec!r}: allowed values: expert, expert:<preset>, random, a path to a .zip, or ensemble:A.zip,B.zip"
    )
