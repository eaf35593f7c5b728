"""Tests of falter_gym.planning.interpolate (eq. 6.4 with the thesis's coefficients)."""

import numpy as np
import pytest

from falter_gym.planning import cubic_coefficients, cubic_interpolate

# Hand computation for the path (0, 0) -> (1, 0) -> (1, 1), end points duplicated as neighbours.
#
# Segment 0: p0 = (0, 0) (duplicate), p1 = (0, 0), p2 = (1, 0), p3 = (1, 1)
#   a0 = p3 - p2 - p0 + p1 = (1, 1) - (1, 0) - (0, 0) + (0, 0) = (0, 1)
#   a1 = p0 - p1 - a0      = (0, 0) - (0, 0) - (0, 1)          = (0, -1)
#   a2 = p2 - p0           = (1, 0)
#   a3 = p1                = (0, 0)
#   mu = 0.1: (0, 1) 0.001 + (0, -1) 0.01 + (1, 0) 0.1 = (0.1, -0.009)
#   mu = 0.5: (0, 1) 0.125 + (0, -1) 0.25 + (1, 0) 0.5 = (0.5, -0.125)
#
# Segment 1: p0 = (0, 0), p1 = (1, 0), p2 = (1, 1), p3 = (1, 1) (duplicate)
#   a0 = (1, 1) - (1, 1) - (0, 0) + (1, 0) = (1, 0)
#   a1 = (0, 0) - (1, 0) - (1, 0)          = (-2, 0)
#   a2 = (1, 1) - (0, 0)                   = (1, 1)
#   a3 = (1, 0)
#   mu = 0.3: (1, 0) 0.027 + (-2, 0) 0.09 + (1, 1) 0.3 + (1, 0) = (1.147, 0.3)
#   mu = 0.5: (1, 0) 0.125 + (-2, 0) 0.25 + (1, 1) 0.5 + (1, 0) = (1.125, 0.5)
PATH = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]])


def test_hand_computed_coefficients() -> None:
    a0, a1, a2, a3 = cubic_coefficients(PATH[0], PATH[0], PATH[1], PATH[2])
    np.testing.assert_allclose(np.array([a0, a1, a2, a3]), [[0, 1], [0, -1], [1, 0], [0, 0]])
    a0, a1, a2, a3 = cubic_coefficients(PATH[0], PATH[1], PATH[2], PATH[2])
    np.testing.assert_allclose(np.array([a0, a1, a2, a3]), [[1, 0], [-2, 0], [1, 1], [1, 0]])


def test_hand_computed_points() -> None:
    curve = cubic_interpolate(PATH)
    assert curve.shape == (21, 2)
    np.testing.assert_allclose(curve[0], [0.0, 0.0])
    np.testing.assert_allclose(curve[1], [0.1, -0.009])
    np.testing.assert_allclose(curve[5], [0.5, -0.125])
    np.testing.assert_allclose(curve[10], [1.0, 0.0])
    np.testing.assert_allclose(curve[13], [1.147, 0.3])
    np.testing.assert_allclose(curve[15], [1.125, 0.5])
    np.testing.assert_allclose(curve[20], [1.0, 1.0])


def test_passes_through_points_and_joins_segments() -> None:
    rng = np.random.default_rng(1)
    pts = rng.normal(size=(6, 3))
    curve = cubic_interpolate(pts, steps=10)
    assert curve.shape == (51, 3)
    np.testing.assert_allclose(curve[::10], pts)
    # Eq. 6.4 at mu = 1 gives p2, so each segment ends where the next starts.
    a0, a1, a2, a3 = cubic_coefficients(pts[0], pts[1], pts[2], pts[3])
    np.testing.assert_allclose(a0 + a1 + a2 + a3, pts[2])


def test_straight_evenly_spaced_line_stays_on_the_line() -> None:
    pts = np.array([[0.9, 0.0, 0.0], [1.2, 0.1, 0.0], [1.5, 0.2, 0.0], [1.8, 0.3, 0.0]])
    curve = cubic_interpolate(pts, steps=5)
    np.testing.assert_allclose(curve[:, 1], (curve[:, 0] - 0.9) / 3.0, atol=1e-12)
    np.testing.assert_allclose(curve[:, 2], 0.0)


def test_short_inputs_and_errors() -> None:
    np.testing.assert_allclose(cubic_interpolate(np.array([[1.0, 2.0, 3.0]])), [[1.0, 2.0, 3.0]])
    assert cubic_interpolate(np.zeros((0, 3))).shape == (0, 3)
    with pytest.raises(ValueError):
        cubic_interpolate(np.zeros((3, 2)), steps=0)
