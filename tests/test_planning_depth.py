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


def test_binary_depth_equals_clamping_then_thresholding_everywhere() -> None:
    """binary_depth's definition (ch. 4.3.6: clamp to the working range, then obstacle = nearer than the
    far end minus the tolerance), computed literally, on random depths in both float widths with NaN,
    infinities, the clamp's ends and the threshold's neighbours, for several ranges."""
    rng = np.random.default_rng(0)
    for dtype in (np.float32, np.float64):
        d = rng.uniform(0.0, 4.0, 20000).astype(dtype)
        d[:100], d[100:200], d[200:300] = np.nan, np.inf, -np.inf
        d[300:400], d[400:500] = 0.9, 3.0
        d[500:600] = 3.0 - 1e-4
        d[600:700] = np.nextafter(3.0 - 1e-4, 0.0)
        for far, near, eps in ((3.0, 0.9, 1e-4), (2.4, 0.9, 1e-4), (3.0, 0.9, 0.0), (1.0, 0.9, 0.2)):
            literal = np.where(clamp_depth(d, near, far) < far - eps, 255, 0).astype(np.uint8)
            np.testing.assert_array_equal(binary_depth(d, far, near_m=near, eps_m=eps), literal)
