"""Tests of falter_gym.planning.depth (ch. 4.3.6 binary depth image, ch. 7.1 clamping)."""

import numpy as np

from falter_gym.planning import binary_depth, clamp_depth


def test_binary_depth_values() -> None:
    depth = np.array([0.5, 0.9, 2.0, 2.99, 3.0, 3.0 - 1e-6, 5.0, np.nan])
    np.testing.assert_array_equal(binary_depth(depth), [255, 255, 255, 255, 0, 0, 0, 255])


def test_binary_depth_dtype_and_shape() -> None:
    out = binary_depth(np.full((48, 64), 3.0, dtype=np.float32))
    assert out.dtype == np.uint8 and out.shape == (48, 64) and not out.any()


def test_saturated_uint8_observation_reads_free() -> None:
    # The observation's encoding u8 = round(255 (d - 0.9) / 2.1), decoded in float32.
    u8 = np.array([255, 254, 0], dtype=np.uint8)
    depth = np.float32(0.9) + u8.astype(np.float32) * np.float32(2.1 / 255.0)
    np.testing.assert_array_equal(binary_depth(depth), [0, 255, 255])


def test_custom_far_range() -> None:
    np.testing.assert_array_equal(binary_depth(np.array([1.5, 2.0, 2.5]), far_m=2.0), [255, 0, 0])


def test_clamp_depth() -> None:
    np.testing.assert_allclose(clamp_depth(np.array([0.1, 1.0, 9.0, np.nan])), [0.9, 1.0, 3.0, 0.9])
