"""Tests of falter_gym.planning.geometry (eq. 4.1/4.2, camera frame x forward, y left, z up)."""

import math

import numpy as np
import pytest

from falter_gym.planning import camera_to_pixel, camera_to_pixels, in_image, pixel_size, pixel_to_camera


def test_pixel_size_matches_eq_4_1_and_4_2() -> None:
    assert pixel_size(3.0, 57.0, 640) == pytest.approx(2 * 3.0 * math.tan(math.radians(28.5)) / 640)
    assert pixel_size(2.0, 43.0, 480) == pytest.approx(2 * 2.0 * math.tan(math.radians(21.5)) / 480)
    sizes = pixel_size(np.array([1.0, 2.0]), 57.0, 64)
    np.testing.assert_allclose(sizes, [pixel_size(1.0, 57.0, 64), pixel_size(2.0, 57.0, 64)])


def test_centre_pixel_is_on_the_optical_axis() -> None:
    np.testing.assert_allclose(pixel_to_camera(2, 1, 1.7, 5, 3), [1.7, 0.0, 0.0], atol=1e-12)


def test_top_left_pixel_is_left_and_up() -> None:
    x, y, z = pixel_to_camera(0, 0, 2.0, 64, 48)
    assert x == 2.0 and y > 0 and z > 0


def test_image_edge_is_the_field_of_view() -> None:
    # The left edge of pixel 0 (u = -0.5) and the top edge of row 0 (v = -0.5) lie on the FOV boundary.
    p = pixel_to_camera(-0.5, -0.5, 1.0, 64, 48)
    assert math.degrees(math.atan2(p[1], p[0])) == pytest.approx(28.5)
    assert math.degrees(math.atan2(p[2], p[0])) == pytest.approx(21.5)


def test_neighbouring_pixels_are_one_pixel_size_apart() -> None:
    d, w, h = 2.5, 64, 48
    a, b, c = (
        pixel_to_camera(10, 7, d, w, h),
        pixel_to_camera(11, 7, d, w, h),
        pixel_to_camera(10, 8, d, w, h),
    )
    assert a[1] - b[1] == pytest.approx(pixel_size(d, 57.0, w))
    assert a[2] - c[2] == pytest.approx(pixel_size(d, 43.0, h))


def test_vectorised_point_cloud_shape() -> None:
    vv, uu = np.mgrid[0:48, 0:64]
    cloud = pixel_to_camera(uu, vv, np.full((48, 64), 2.0), 64, 48)
    assert cloud.shape == (48, 64, 3)
    np.testing.assert_allclose(cloud[5, 7], pixel_to_camera(7, 5, 2.0, 64, 48))
    np.testing.assert_allclose(cloud[..., 0], 2.0)


def test_round_trip_pixel_camera_pixel() -> None:
    rng = np.random.default_rng(0)
    u, v, d = rng.uniform(-0.5, 63.5, 100), rng.uniform(-0.5, 47.5, 100), rng.uniform(0.9, 3.0, 100)
    points = pixel_to_camera(u, v, d, 64, 48, 60.0, 45.0)
    uv = camera_to_pixels(points, 64, 48, 60.0, 45.0)
    np.testing.assert_allclose(uv, np.stack([u, v], axis=1), atol=1e-9)
    assert camera_to_pixel(points[3], 64, 48, 60.0, 45.0) == pytest.approx((u[3], v[3]))


def test_points_behind_the_camera_do_not_project() -> None:
    assert camera_to_pixel(np.array([-1.0, 0.0, 0.0]), 64, 48) is None
    assert camera_to_pixel(np.array([0.0, 1.0, 0.0]), 64, 48) is None
    uv = camera_to_pixels(np.array([[1.0, 0.0, 0.0], [-1.0, 0.2, 0.1], [np.nan, 0, 0]]), 64, 48)
    assert np.isfinite(uv[0]).all() and np.isnan(uv[1:]).all()


def test_in_image() -> None:
    assert in_image(0.0, 0.0, 64, 48) and in_image(63.4, 47.4, 64, 48)
    assert not in_image(63.5, 0.0, 64, 48) and not in_image(-0.6, 0.0, 64, 48)
    assert not in_image(math.nan, 0.0, 64, 48)
