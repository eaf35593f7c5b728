"""The per-step data an env sends through a vector env's pipe, and the state vector built on floats."""

from __future__ import annotations

import math
import pickle
from multiprocessing.reduction import ForkingPickler

import gymnasium as gym
import numpy as np
import pytest

import falter_gym  # noqa: F401
from falter_gym.envs.falter_env import _STATE_LIMITS, InfoVector, _info_vector
from falter_gym.envs.quadrotor import Kinematics


def _round_trip(obj: object) -> object:
    return pickle.loads(ForkingPickler.dumps(obj))  # what multiprocessing's Connection does


@pytest.fixture
def stepped():
    env = gym.make("falter_gym/Rooms-v0")
    env.reset(seed=11)
    for a in np.random.default_rng(1).uniform(-1, 1, (5, 4)).astype(np.float32):
        _, _, terminated, _, info = env.step(a)
        assert not terminated
    yield env, info
    env.close()


def test_info_vectors_are_float64_arrays_that_unpickle_as_plain_arrays(stepped):
    env, info = stepped
    for key in ("position", "velocity"):
        vec = info[key]
        assert isinstance(vec, np.ndarray) and vec.dtype == np.float64 and vec.shape == (3,)
        back = _round_trip(vec)
        assert type(back) is np.ndarray and back.dtype == np.float64 and np.array_equal(back, vec)
    assert np.array_equal(info["position"], env.unwrapped.trajectory()[-1])
    assert np.array_equal(info["velocity"], env.unwrapped.copter.kinematics().velocity)


def test_info_pickles_smaller_than_with_plain_arrays(stepped):
    _, info = stepped
    plain = {k: np.asarray(v) if isinstance(v, np.ndarray) else v for k, v in info.items()}
    assert all(type(v) is np.ndarray for k, v in plain.items() if k in ("position", "velocity"))
    assert len(ForkingPickler.dumps(info)) < len(ForkingPickler.dumps(plain)) - 100
    back = _round_trip(info)
    assert back.keys() == info.keys()
    for key, value in info.items():
        assert np.array_equal(back[key], value) if isinstance(value, np.ndarray) else back[key] == value


def test_info_vectors_are_copies_and_derived_arrays_keep_dtype_and_shape(stepped):
    env, info = stepped
    before = env.unwrapped.trajectory()[-1].copy()
    info["position"][:] = -1.0  # the caller's copy: the episode's trajectory is untouched
    assert np.array_equal(env.unwrapped.trajectory()[-1], before)
    vec = _info_vector(np.array([0.1, -2.0, 3.5]))
    for derived in (vec.astype(np.float32), vec[None], vec[:2], vec - 1.0, vec.copy()):
        back = _round_trip(derived)
        assert type(back) is np.ndarray
        assert back.dtype == derived.dtype and back.shape == derived.shape and np.array_equal(back, derived)
    assert isinstance(vec - 1.0, InfoVector)


def _state_reference(env) -> np.ndarray:  # type: ignore[no-untyped-def]
    """The state vector with numpy arithmetic throughout (the formulas of the env's docstring)."""
    u = env.unwrapped
    kin = u._kin
    yaw = kin.yaw
    to_yaw = np.array([[math.cos(yaw), math.sin(yaw), 0.0], [-math.sin(yaw), math.cos(yaw), 0.0], [0.0, 0.0, 1.0]])
    waypoint = np.append(u.route.point_at(u._route_s + u.cfg.route_lookahead), u.world.goal[2])
    state = np.concatenate(
        [
            [float(x) for x in to_yaw @ (waypoint - kin.position)],
            [float(x) for x in to_yaw @ (u.world.goal - kin.position)],
            [float(x) for x in to_yaw @ kin.velocity],
            [float(kin.angular_velocity_body[2]), float(kin.position[2]), math.sin(yaw), math.cos(yaw)],
            [kin.roll, kin.pitch],
        ]
    ).astype(np.float32)
    return np.clip(state, -_STATE_LIMITS, _STATE_LIMITS)


def test_state_matches_the_numpy_formulas_including_clipping(stepped):
    env, _ = stepped
    u = env.unwrapped
    rng = np.random.default_rng(3)
    for _ in range(20):
        obs, *_ = env.step(rng.uniform(-1, 1, 4).astype(np.float32))
        np.testing.assert_allclose(obs["state"], _state_reference(env), rtol=1e-6, atol=1e-6)
    kin = u._kin
    u._kin = Kinematics(
        position=kin.position + np.array([500.0, -500.0, 0.0]),
        rotation=kin.rotation,
        yaw=kin.yaw,
        roll=math.nan,
        pitch=kin.pitch,
        velocity=np.array([40.0, -60.0, 25.0]),
        angular_velocity_body=np.array([0.0, 0.0, -80.0]),
    )
    u._locate(u._kin.position.tolist())
    state, reference = u._state(), _state_reference(env)
    assert np.abs(state[:10]).max() == pytest.approx(100.0) and state[9] == -50.0 and math.isnan(state[13])
    np.testing.assert_allclose(state, reference, rtol=1e-6, atol=1e-6)
    assert np.all(np.isnan(state) == np.isnan(reference))
