"""InlineSubprocVecEnv: the same results as SB3's SubprocVecEnv, env 0 stepped in the calling process;
GroupedSubprocVecEnv: the same results as a DummyVecEnv, the envs split over worker processes."""

from __future__ import annotations

import os

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecNormalize

import falter_gym  # noqa: F401
from falter_gym.agents.vec_env import GroupedSubprocVecEnv, InlineSubprocVecEnv

ENV_ID = "falter_gym:falter_gym/Rooms-v0"


def _make() -> gym.Env:
    return gym.make(ENV_ID, max_episode_steps=30)  # short episodes: auto-resets happen in the run


def _run(venv, steps: int = 70, close: bool = True) -> list:
    venv.seed(1_000_000)
    out = [venv.reset()]
    rng = np.random.default_rng(0)
    for _ in range(steps):
        obs, reward, done, info = venv.step(rng.uniform(-1, 1, (venv.num_envs, 4)).astype(np.float32))
        # per env: its position, the truncation flag and the final observation SB3's VecEnvs add
        out.append((obs, reward, done, [_info_fields(i) for i in info]))
    if close:
        venv.close()
    return out


def _info_fields(info: dict) -> tuple:
    final = info.get("terminal_observation")
    return (
        info["position"].tolist(),
        info["TimeLimit.truncated"],
        None if final is None else (final["depth"].tobytes(), final["state"].tobytes()),
    )


def _same_runs(got: list, ref: list, exact_rewards_from: int) -> int:
    """Assert two :func:`_run` results equal (observations, dones, positions exactly; rewards of envs from
    ``exact_rewards_from`` on exactly, the others to float32 rounding); returns the number of dones."""
    for key in ("depth", "state"):
        np.testing.assert_array_equal(got[0][key], ref[0][key])
    dones = 0
    for (o1, r1, d1, p1), (o2, r2, d2, p2) in zip(got[1:], ref[1:]):
        for key in ("depth", "state"):
            np.testing.assert_array_equal(o1[key], o2[key])
        np.testing.assert_allclose(r1, r2, rtol=1e-6)
        np.testing.assert_array_equal(r1[exact_rewards_from:], r2[exact_rewards_from:])
        np.testing.assert_array_equal(d1, d2)
        assert p1 == p2
        dones += int(d1.sum())
    return dones


def test_inline_steps_exactly_like_subproc() -> None:
    ref = _run(SubprocVecEnv([_make] * 3, start_method="forkserver"))
    got = _run(InlineSubprocVecEnv([_make] * 3, start_method="forkserver"))
    # env 0's reward went through DummyVecEnv's float32 buffer: equal to float32 rounding, the rest exactly.
    assert _same_runs(got, ref, exact_rewards_from=1) >= 3  # every env auto-reset at least once


@pytest.mark.parametrize(
    "make_venv",
    [
        lambda fns: InlineSubprocVecEnv(fns, start_method="forkserver"),
        lambda fns: GroupedSubprocVecEnv(fns, n_workers=2, start_method="forkserver"),
        lambda fns: GroupedSubprocVecEnv(fns, n_workers=2, start_method="forkserver", inline=True, spin_s=0.002),
    ],
    ids=["inline", "grouped", "grouped-inline-spin"],
)
def test_attribute_access_maps_indices_and_wraps(make_venv) -> None:
    venv = make_venv([_make] * 3)
    try:
        venv.seed(1_000_000)
        venv.reset()
        goals = [w.goal.tolist() for w in venv.get_attr("world")]
        assert len({tuple(g) for g in goals}) == 3  # three different worlds, in env order
        assert [w.goal.tolist() for w in venv.get_attr("world", [2, 0])] == [goals[2], goals[0]]
        assert venv.env_is_wrapped(gym.wrappers.TimeLimit) == [True] * 3
        venv.set_attr("probe", 7, [1])
        assert venv.get_attr("probe", [1]) == [7]
        obs = VecNormalize(venv, norm_obs_keys=["state"]).reset()
        assert obs["state"].shape == (3, 15) and obs["depth"].dtype == np.uint8
    finally:
        venv.close()


def test_bad_sizes_are_clear_errors() -> None:
    with pytest.raises(ValueError, match="at least 2 envs"):
        InlineSubprocVecEnv([_make])
    with pytest.raises(ValueError, match="n_workers must be in 1..3"):
        GroupedSubprocVecEnv([_make] * 3, n_workers=4)
    with pytest.raises(ValueError, match="spin_s must be in"):
        GroupedSubprocVecEnv([_make] * 3, n_workers=2, spin_s=-1.0)


@pytest.mark.parametrize(
    ("inline", "spin_s", "prepare"), [(False, 0.0, True), (True, 0.0, True), (True, 0.002, True), (True, 0.002, False)]
)
def test_grouped_steps_exactly_like_dummy(inline: bool, spin_s: float, prepare: bool) -> None:
    ref = _run(DummyVecEnv([_make] * 5))
    venv = GroupedSubprocVecEnv(
        [_make] * 5, n_workers=2, start_method="forkserver", inline=inline, spin_s=spin_s, prepare_worlds=prepare
    )
    assert venv.groups == [[0, 1], [2, 3, 4]]
    assert len(venv.processes) == (1 if inline else 2)  # inline: group 0 steps in this process
    try:
        got = _run(venv, close=False)
        # worlds prepared while a process waited (not necessarily every one): the same episodes
        prepared = venv.get_attr("prepared_resets")
        assert (sum(prepared) > 0) == prepare
    finally:
        venv.close()
    assert _same_runs(got, ref, exact_rewards_from=0) >= 5  # every env auto-reset at least once


def test_make_vec_env_grouped_and_bad_name() -> None:
    from falter_gym.agents.config import EnvSpec
    from falter_gym.agents.envs import make_vec_env

    spec = EnvSpec(max_episode_steps=30)
    venv = make_vec_env(spec, 4, "train", 0, "grouped")
    try:
        assert isinstance(venv, GroupedSubprocVecEnv)
        assert len(venv.groups) == min(4, len(os.sched_getaffinity(0)))
        assert sorted(i for g in venv.groups for i in g) == [0, 1, 2, 3]
        assert venv.reset()["depth"].shape == (4, 1, 48, 64)
    finally:
        venv.close()
    venv = make_vec_env(spec, 4, "train", 0, "spin")
    try:
        assert isinstance(venv, GroupedSubprocVecEnv)
        if len(venv.groups) > 1:  # several cores: the first share steps in this process, the pipes polled
            assert len(venv.processes) == len(venv.groups) - 1 and venv.spin_s > 0
        assert venv.reset()["depth"].shape == (4, 1, 48, 64)
    finally:
        venv.close()
    with pytest.raises(ValueError, match="allowed values: subproc, inline, grouped, spin, dummy"):
        make_vec_env(spec, 2, "train", 0, "threads")


def test_training_envs_prepare_the_worlds_of_their_seeded_resets() -> None:
    """``make_vec_env``'s envs reset with the split's seeds (``SplitSeeds``): a ``GroupedSubprocVecEnv``
    prepares the worlds of exactly those resets, and the episodes equal a ``DummyVecEnv``'s."""
    from falter_gym.agents.config import EnvSpec
    from falter_gym.agents.envs import make_vec_env

    spec = EnvSpec(max_episode_steps=30)
    ref = _run(make_vec_env(spec, 4, "train", 0, "dummy"))
    venv = make_vec_env(spec, 4, "train", 0, "spin")
    try:
        assert isinstance(venv, GroupedSubprocVecEnv)
        got = _run(venv, close=False)
        assert sum(venv.get_attr("prepared_resets")) > 0
    finally:
        venv.close()
    assert _same_runs(got, ref, exact_rewards_from=0) >= 4


def test_grouped_handles_plain_box_observations_and_frees_its_shared_block() -> None:
    """An unstructured (Box) observation and a Discrete action space pass the shared buffers like a
    DummyVecEnv's, auto-resets included; closing unlinks the shared-memory block."""
    from multiprocessing import shared_memory

    def cartpole() -> gym.Env:
        return gym.make("CartPole-v1")

    def run(venv) -> list:
        venv.seed(3)
        out = [venv.reset().copy()]
        rng = np.random.default_rng(1)
        for _ in range(60):
            obs, reward, done, info = venv.step(rng.integers(0, 2, venv.num_envs))
            finals = [i.get("terminal_observation") for i in info]
            out.append((obs, reward, done, [None if f is None else f.tolist() for f in finals]))
        return out

    ref = run(DummyVecEnv([cartpole] * 3))
    venv = GroupedSubprocVecEnv([cartpole] * 3, n_workers=2, start_method="forkserver", inline=True)
    name = venv.buffers.shm.name
    got = run(venv)
    venv.close()
    np.testing.assert_array_equal(got[0], ref[0])
    dones = 0
    for (o1, r1, d1, f1), (o2, r2, d2, f2) in zip(got[1:], ref[1:]):
        np.testing.assert_array_equal(o1, o2)
        np.testing.assert_array_equal(r1, r2)
        np.testing.assert_array_equal(d1, d2)
        assert f1 == f2
        dones += int(d1.sum())
    assert dones >= 3  # CartPole episodes under random actions end within 60 steps
    with pytest.raises(FileNotFoundError):
        shared_memory.SharedMemory(name=name)
