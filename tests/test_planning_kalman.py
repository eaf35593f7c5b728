"""Tests of falter_gym.planning.kalman (target smoothing of ch. 6.1, thesis Q = textbook R)."""

import itertools

import numpy as np
import pytest

from falter_gym.planning import KalmanState, filter_step, filter_track, init_state, predict, update


def _noisy_step(n: int = 300, jump_at: int = 100, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Target (x, y) [px] jumping from (20, 30) to (60, 10), with sigma = 3 px noise."""
    rng = np.random.default_rng(seed)
    truth = np.where(np.arange(n)[:, None] < jump_at, [20.0, 30.0], [60.0, 10.0])
    return truth, truth + rng.normal(0.0, 3.0, size=(n, 2))


def test_q_zero_is_no_filter() -> None:
    _, z = _noisy_step()
    np.testing.assert_array_equal(filter_track(z, sensor_var=0.0), z)
    state = KalmanState(x=np.array([1.0, 2.0]), P=np.zeros((2, 2)))
    np.testing.assert_array_equal(update(state, np.array([5.0, -4.0]), 0.0).x, [5.0, -4.0])


def test_larger_q_is_smoother() -> None:
    _, z = _noisy_step()
    outputs = [filter_track(z, sensor_var=q) for q in (0.0, 10.0, 100.0, 1000.0)]
    plateau_var = [out[200:].var(axis=0).sum() for out in outputs]
    jitter = [np.diff(out, axis=0).std() for out in outputs]
    assert all(a > b for a, b in itertools.pairwise(plateau_var))
    assert all(a > b for a, b in itertools.pairwise(jitter))


def test_larger_q_converges_slower() -> None:
    truth, z = _noisy_step()

    def settle_frames(out: np.ndarray) -> int:
        err = np.linalg.norm(out[100:] - truth[100:], axis=1)
        return int(np.argmax(err < 0.5 * np.linalg.norm(truth[0] - truth[-1])))

    frames = [settle_frames(filter_track(z, sensor_var=q)) for q in (0.0, 100.0, 1000.0)]
    assert frames[0] <= frames[1] < frames[2]


@pytest.mark.parametrize("sensor_var", [1.0, 100.0, 1000.0])
def test_converges_to_a_constant_input(sensor_var: float) -> None:
    target = np.array([42.0, -7.0])
    state = init_state(np.zeros(2), var=10.0)
    for _ in range(2000):
        state = update(predict(state, 1.0), target, sensor_var)
    np.testing.assert_allclose(state.x, target, atol=1e-6)


def test_steady_state_gain_matches_documented_formula() -> None:
    q, r = 1.0, 100.0
    state = init_state(np.zeros(2), var=5.0)
    for _ in range(500):
        state = update(predict(state, q), np.zeros(2), r)
    prior = predict(state, q).P[0, 0]
    assert prior == pytest.approx((q + np.sqrt(q * q + 4 * q * r)) / 2)


def test_functions_are_pure() -> None:
    state = init_state(np.array([1.0, 1.0]), var=4.0)
    x, p = state.x.copy(), state.P.copy()
    update(predict(state, 2.0), np.array([3.0, 3.0]), 1.0)
    np.testing.assert_array_equal(state.x, x)
    np.testing.assert_array_equal(state.P, p)


def test_filter_step_initialises_and_predicts_without_measurement() -> None:
    assert filter_step(None, None, 10.0) is None
    state = filter_step(None, np.array([3.0, 4.0]), 10.0)
    assert state is not None
    np.testing.assert_array_equal(state.x, [3.0, 4.0])
    held = filter_step(state, None, 10.0)
    assert held is not None
    np.testing.assert_array_equal(held.x, [3.0, 4.0])
    assert held.P[0, 0] > state.P[0, 0]
    out = filter_track(np.array([[1.0, 1.0], [np.nan, np.nan], [1.0, 1.0]]), 5.0)
    np.testing.assert_allclose(out, 1.0)


def test_negative_variances_are_rejected() -> None:
    state = init_state(np.zeros(2))
    with pytest.raises(ValueError):
        update(state, np.zeros(2), -1.0)
    with pytest.raises(ValueError):
        predict(state, -1.0)
