"""Tests of falter_gym.planning.dead_reckoning (ch. 8, eq. 8.1)."""

import numpy as np

from falter_gym.planning import dead_reckon, dead_reckon_track


def test_thesis_step_constant_velocity() -> None:
    # 1.5 m/s, zero acceleration, 0.5 s sampling: 0.75 m per step.
    np.testing.assert_allclose(dead_reckon(np.array([2.0, 1.0]), np.array([1.5, 0.0]), 0.5), [2.75, 1.0])


def test_step_with_acceleration() -> None:
    # X = V t + a t^2 / 2 + X_old = 2 * 0.5 + 4 * 0.25 / 2 + 1 = 2.5
    assert dead_reckon(1.0, 2.0, 0.5, acceleration=4.0) == 2.5


def test_track_matches_stepwise_loop() -> None:
    rng = np.random.default_rng(3)
    v, a = rng.normal(size=(20, 3)), rng.normal(size=(20, 3))
    track = dead_reckon_track(np.array([1.0, -2.0, 0.5]), v, 0.1, a)
    x = np.array([1.0, -2.0, 0.5])
    expected = [x]
    for vi, ai in zip(v, a, strict=True):
        x = dead_reckon(x, vi, 0.1, ai)
        expected.append(x)
    assert track.shape == (21, 3)
    np.testing.assert_allclose(track, np.array(expected))


def test_track_error_is_additive() -> None:
    # A constant velocity bias of 0.1 m/s makes the position error grow linearly (fig. 8.4).
    true = dead_reckon_track(np.zeros(2), np.tile([1.5, 0.0], (10, 1)), 0.5)
    biased = dead_reckon_track(np.zeros(2), np.tile([1.6, 0.0], (10, 1)), 0.5)
    np.testing.assert_allclose(biased[:, 0] - true[:, 0], 0.05 * np.arange(11))
