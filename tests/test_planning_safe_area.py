"""Tests of falter_gym.planning.safe_area (spiral scan of fig. 6.2, ch. 6.1)."""

import itertools

import numpy as np
import pytest

from falter_gym.planning import (
    SafeArea,
    centre_start,
    find_safe_area,
    iter_spiral,
    naive_find_safe_area,
    safe_area,
    scaled_rect_wh,
    spiral_index,
    spiral_offsets,
)


def _brute_force_free_centres(binary: np.ndarray, rect_wh: tuple[int, int]) -> np.ndarray:
    """All ``(x, y)`` centres of all-zero rectangles fully inside the image."""
    w, h = rect_wh
    rows, cols = binary.shape
    out = [
        (x0 + w // 2, y0 + h // 2)
        for y0 in range(rows - h + 1)
        for x0 in range(cols - w + 1)
        if not binary[y0 : y0 + h, x0 : x0 + w].any()
    ]
    return np.array(out, dtype=int).reshape(-1, 2)


def _random_binary(rng: np.random.Generator, shape: tuple[int, int]) -> np.ndarray:
    """Random blocky obstacle image, 255 = obstacle."""
    img = np.zeros(shape, dtype=np.uint8)
    for _ in range(rng.integers(0, 8)):
        y, x = rng.integers(0, shape[0]), rng.integers(0, shape[1])
        img[y : y + rng.integers(1, 12), x : x + rng.integers(1, 16)] = 255
    return img


def test_spiral_starts_right_down_left_up() -> None:
    expected = [(0, 0), (1, 0), (1, 1), (0, 1), (-1, 1), (-1, 0), (-1, -1), (0, -1), (1, -1), (2, -1)]
    np.testing.assert_array_equal(spiral_offsets(10), expected)
    assert spiral_offsets(0).shape == (0, 2)


@pytest.mark.parametrize("radius", [0, 1, 2, 5, 9])
def test_spiral_fills_squares_ring_by_ring(radius: int) -> None:
    pts = spiral_offsets((2 * radius + 1) ** 2)
    assert len({tuple(p) for p in pts}) == len(pts)
    assert np.abs(pts).max() == radius


def test_spiral_index_inverts_spiral_offsets() -> None:
    pts = spiral_offsets(61**2)
    np.testing.assert_array_equal(spiral_index(pts[:, 0], pts[:, 1]), np.arange(len(pts)))
    # Hand-checked: the 10th point (index 9) is (2, -1); (-2, -2) closes the second cycle at 4 + 16 = 20.
    assert int(spiral_index(np.array(2), np.array(-1))) == 9
    assert int(spiral_index(np.array(-2), np.array(-2))) == 20


def test_iter_spiral_matches_spiral_offsets() -> None:
    walked = np.array(list(itertools.islice(iter_spiral((5, -3), step=3), 200)))
    np.testing.assert_array_equal(walked, np.array([5, -3]) + 3 * spiral_offsets(200))


def test_scaled_rect() -> None:
    assert scaled_rect_wh((640, 480)) == (150, 50)
    assert scaled_rect_wh((64, 48)) == (15, 5)
    assert scaled_rect_wh((80, 60)) == (19, 6)


def test_all_free_gives_the_centre() -> None:
    binary = np.zeros((48, 64), dtype=np.uint8)
    area = find_safe_area(binary, (16, 6))
    assert area == SafeArea(centre=(32, 24), rect=(24, 21, 16, 6), end=(32, 24), n_tested=1)
    assert area.centre == centre_start((64, 48), (16, 6))
    assert naive_find_safe_area(binary, (16, 6)) == area


def test_obstacle_on_the_left_gives_a_rectangle_on_the_right() -> None:
    binary = np.zeros((48, 64), dtype=np.uint8)
    binary[:, :40] = 255
    area = find_safe_area(binary, (15, 5))
    assert area is not None
    x0, y0, w, h = area.rect
    assert x0 >= 40 and x0 + w <= 64 and y0 >= 0 and y0 + h <= 48
    assert not binary[y0 : y0 + h, x0 : x0 + w].any()
    assert area.end == area.centre
    assert naive_find_safe_area(binary, (15, 5)) == area


def test_fully_blocked_gives_none() -> None:
    binary = np.full((48, 64), 255, dtype=np.uint8)
    assert find_safe_area(binary, (15, 5)) is None
    assert naive_find_safe_area(binary, (15, 5)) is None
    # A checkerboard of single obstacle pixels every 4 px leaves no 15x5 hole.
    sparse = np.zeros((48, 64), dtype=np.uint8)
    sparse[::4, ::4] = 255
    assert find_safe_area(sparse, (15, 5), start_xy=(0, 0), step=2) is None


def test_full_resolution_blocked_terminates_fast() -> None:
    binary = np.full((480, 640), 255, dtype=np.uint8)
    binary[0, 0] = 0
    assert find_safe_area(binary, (150, 50), start_xy=(0, 0)) is None


def test_rectangle_larger_than_image_gives_none() -> None:
    assert find_safe_area(np.zeros((4, 4), dtype=np.uint8), (5, 2)) is None
    assert naive_find_safe_area(np.zeros((4, 4), dtype=np.uint8), (2, 5)) is None


def test_previous_end_point_finds_the_nearest_free_area() -> None:
    # Two free pockets, left and right; everything else blocked.
    binary = np.full((48, 64), 255, dtype=np.uint8)
    binary[20:30, 2:20] = 0
    binary[10:18, 44:62] = 0
    left = find_safe_area(binary, (15, 5), start_xy=(12, 26))
    right = find_safe_area(binary, (15, 5), start_xy=(50, 12))
    assert left is not None and right is not None
    assert left.rect[0] >= 2 and left.rect[0] + 15 <= 20
    assert right.rect[0] >= 44 and right.rect[0] + 15 <= 62
    # Carrying the end point over to an unchanged frame finds the same area again, at once.
    again = find_safe_area(binary, (15, 5), start_xy=left.end)
    assert again is not None and again.centre == left.centre and again.n_tested == 1


def test_result_is_chebyshev_nearest_free_centre() -> None:
    rng = np.random.default_rng(7)
    for _ in range(30):
        binary = _random_binary(rng, (30, 40))
        start = (int(rng.integers(0, 40)), int(rng.integers(0, 30)))
        area = find_safe_area(binary, (7, 3), start_xy=start)
        free = _brute_force_free_centres(binary, (7, 3))
        if len(free) == 0:
            assert area is None
            continue
        assert area is not None
        nearest = np.abs(free - np.array(start)).max(axis=1).min()
        assert max(abs(area.centre[0] - start[0]), abs(area.centre[1] - start[1])) == nearest


@pytest.mark.parametrize("compiled", [True, False], ids=["walk", "rings"])
@pytest.mark.parametrize("step", [1, 2, 3])
def test_integral_and_naive_scans_agree_on_random_images(
    monkeypatch: pytest.MonkeyPatch, step: int, compiled: bool
) -> None:
    monkeypatch.setattr(safe_area, "HAVE_NUMBA", compiled and safe_area.HAVE_NUMBA)
    rng = np.random.default_rng(step)
    for _ in range(40):
        shape = (int(rng.integers(8, 40)), int(rng.integers(8, 50)))
        binary = _random_binary(rng, shape)
        rect = (int(rng.integers(1, 12)), int(rng.integers(1, 8)))
        start = (float(rng.uniform(-20, shape[1] + 20)), float(rng.uniform(-20, shape[0] + 20)))
        fast = find_safe_area(binary, rect, start_xy=start, step=step)
        slow = naive_find_safe_area(binary, rect, start_xy=start, step=step)
        assert fast == slow
        if fast is not None:
            x0, y0, w, h = fast.rect
            assert x0 >= 0 and y0 >= 0 and x0 + w <= shape[1] and y0 + h <= shape[0]
            assert not binary[y0 : y0 + h, x0 : x0 + w].any()


@pytest.mark.parametrize("compiled", [True, False], ids=["walk", "rings"])
@pytest.mark.parametrize("near_max", [1, 50])
@pytest.mark.parametrize("step", [1, 2, 3])
def test_whole_image_search_agrees_with_the_naive_scan(
    monkeypatch: pytest.MonkeyPatch, step: int, near_max: int, compiled: bool
) -> None:
    """Past the first spiral points (walked by the compiled loop, or without numba tested ring by ring) the
    scan switches to the closed-form search; each must give the naive walk's result."""
    monkeypatch.setattr(safe_area, "HAVE_NUMBA", compiled and safe_area.HAVE_NUMBA)
    monkeypatch.setattr(safe_area, "_WALK_MAX", near_max)
    monkeypatch.setattr(safe_area, "_RING_SEARCH_MAX", near_max)
    rng = np.random.default_rng(10 + step)
    for _ in range(40):
        shape = (int(rng.integers(8, 60)), int(rng.integers(8, 80)))
        binary = (rng.random(shape) < rng.uniform(0.0, 0.12)).astype(np.uint8)
        rect = (int(rng.integers(1, 12)), int(rng.integers(1, 8)))
        start = (float(rng.uniform(-20, shape[1] + 20)), float(rng.uniform(-20, shape[0] + 20)))
        assert find_safe_area(binary, rect, start_xy=start, step=step) == naive_find_safe_area(
            binary, rect, start_xy=start, step=step
        )


def test_invalid_arguments() -> None:
    with pytest.raises(ValueError):
        find_safe_area(np.zeros((3, 4, 1), dtype=np.uint8), (1, 1))
    with pytest.raises(ValueError):
        find_safe_area(np.zeros((8, 8), dtype=np.uint8), (2, 2), step=0)
    with pytest.raises(ValueError):
        find_safe_area(np.zeros((8, 8), dtype=np.uint8), (2, 2), start_xy=(np.nan, 1.0))


def test_a_free_area_beyond_the_walked_spiral_is_found_as_the_naive_scan_finds_it() -> None:
    """At the thesis's 640x480 with its 150x50 rectangle, the only free area lies ~200 px from the start,
    beyond the compiled walk's 127 rings: the whole-image search takes over with the same result."""
    binary = np.full((480, 640), 255, np.uint8)
    binary[300:380, 500:640] = 0  # free: 140 px wide, too narrow for 150
    binary[390:450, 420:600] = 0  # free: 180 x 60, holds the rectangle
    area = find_safe_area(binary, (150, 50), start_xy=(200.0, 100.0))
    assert area is not None and area.n_tested > safe_area._WALK_MAX
    assert area == naive_find_safe_area(binary, (150, 50), start_xy=(200.0, 100.0))
    x0, y0, w, h = area.rect
    assert not binary[y0 : y0 + h, x0 : x0 + w].any()
