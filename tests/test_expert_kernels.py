"""The expert's compiled loops equal their numpy references (falter_gym.baselines.kernels)."""

import gymnasium as gym
import numpy as np
import pytest

import falter_gym  # noqa: F401
from falter_gym.baselines import FalterExpert
from falter_gym.baselines.expert import _norm
from falter_gym.baselines.kernels import (
    in_cone_reference,
    mark_band_rays,
    mark_band_rays_reference,
    mark_in_cone,
    mark_points_seen,
    numpy_references,
)
from falter_gym.planning.obstacle_map import ObstacleMap


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_compiled_marking_marks_the_same_cells_as_the_reference(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n, steps = 40, np.arange(0.0, 3.0 + 1e-9, 0.1)
    rays = rng.normal(size=(200, 3))
    rays /= np.linalg.norm(rays, axis=1, keepdims=True)
    rays[:20, 2] = 0.0  # level rays: inside the band they start in, never inside the others
    reach = rng.uniform(0.9, 3.0, 200).astype(np.float32)  # the expert's readings are float32
    lo = np.array([[-1.1], [-0.25], [0.4]])  # band bottoms relative to the camera [m]
    hi = lo + 0.5
    origin, offset = rng.uniform(-1.0, 1.0, 2), np.array([0.25, -0.02])
    yaw = float(rng.uniform(-np.pi, np.pi))
    fast, slow = np.zeros((3, n, n), bool), np.zeros((3, n, n), bool)
    mark_band_rays(fast, origin, offset, rays, reach, lo, hi, 0.1, steps, yaw, 0.1)
    mark_band_rays_reference(slow, origin, offset, rays, reach, lo, hi, 0.1, steps, yaw, 0.1)
    assert slow.sum() > 100 and slow.sum(axis=(1, 2)).min() > 0  # many cells, in every band
    np.testing.assert_array_equal(fast, slow)


@pytest.mark.parametrize("mark", [mark_band_rays, mark_band_rays_reference], ids=["compiled", "reference"])
def test_a_level_ray_marks_the_cells_it_crosses(mark) -> None:  # type: ignore[no-untyped-def]
    """Hand-computed: one level ray along +x from the origin, yaw 0, reading 1.1 m, stretches ending 0.1 m
    before it -> x = 0.0 .. 1.0 in the band around the camera, nothing in a band above it."""
    seen = np.zeros((2, 10, 10), bool)
    steps = np.arange(0.0, 3.0 + 1e-9, 0.1)
    lo, hi = np.array([[-0.25], [0.3]]), np.array([[0.25], [0.8]])
    mark(seen, np.zeros(2), np.zeros(2), np.array([[1.0, 0.0, 0.0]]), np.array([1.1]), lo, hi, 0.1, steps, 0.0, 0.2)
    # cells of 0.2 m, the grid's centre cell is 5: x in [0, 1.0] covers columns 5..10 -> 5..9 on the map
    assert seen[0, 5].nonzero()[0].tolist() == [5, 6, 7, 8, 9]
    assert seen.sum() == 5


def test_ray_marking_refuses_a_reach_per_ray_mismatch() -> None:
    """The compiled loop reads one reach per ray without bounds checks: 4 rays with 2 readings (a depth image
    sub-sampled otherwise than its rays) must fail loudly instead of reading past the array."""
    seen = np.zeros((1, 10, 10), bool)
    steps, lo, hi = np.arange(0.0, 3.0 + 1e-9, 0.1), np.array([[-0.25]]), np.array([[0.25]])
    rays = np.tile([1.0, 0.0, 0.0], (4, 1))
    with pytest.raises(ValueError, match="4 rays but 2 reach"):
        mark_band_rays(seen, np.zeros(2), np.zeros(2), rays, np.ones(2), lo, hi, 0.1, steps, 0.0, 0.2)
    assert not seen.any()


def test_one_point_to_cell_equals_the_batch_conversion() -> None:
    """The single-point fast path of ObstacleMap.to_cell gives the batch path's cells, cell edges included."""
    omap = ObstacleMap.empty(64.0, 0.1, (1.5,), 0.25)
    rng = np.random.default_rng(3)
    pts = rng.uniform(-40.0, 40.0, (5000, 2))
    pts[:500] = np.round(pts[:500], 1)  # on cell edges (as far as 0.1 is representable)
    pts[500:600] = -pts[:100]
    assert np.array_equal(omap.to_cell(pts), np.stack([omap.to_cell(q) for q in pts]))
    assert np.array_equal(omap.to_cell(pts), np.array([omap.cell(q) for q in pts]))  # (Python ints)
    assert omap.to_cell(np.array([0.0, -0.05])).tolist() == [319, 320]
    assert omap.cell(np.array([0.0, -0.05])) == (319, 320)


def test_compiled_disc_marking_equals_the_map_marking() -> None:
    """kernels.mark_points_seen marks the cells of ObstacleMap.mark_seen, points off the map left out."""
    rng = np.random.default_rng(4)
    for band in (0, 2):
        fast, slow = (
            ObstacleMap.empty(6.4, 0.1, (0.7, 1.5, 2.3), 0.25),
            ObstacleMap.empty(6.4, 0.1, (0.7, 1.5, 2.3), 0.25),
        )
        for _ in range(50):
            origin = rng.uniform(-3.5, 3.5, 2)  # (near and over the map's edges at +-3.2 m)
            offsets = np.round(rng.uniform(-0.5, 0.5, (64, 2)), int(rng.integers(1, 4)))
            mark_points_seen(fast, origin, offsets, band)
            slow.mark_seen(origin + offsets, band)
        assert slow.seen[band].sum() > 100 and not np.delete(slow.seen, band, axis=0).any()
        np.testing.assert_array_equal(fast.seen, slow.seen)


def test_compiled_view_cone_equals_the_reference_at_its_edges() -> None:
    """kernels.mark_in_cone (the bearing wrapped without fmod where that is exact) gives the numpy test's
    cells, for bearings on the cone's edges and on the wrap's period edges, and for yaws far beyond pi."""
    rng = np.random.default_rng(5)
    two_pi = 2.0 * np.pi
    for trial in range(60):
        yaw = float(rng.uniform(-30.0, 30.0)) if trial % 2 else float(rng.uniform(-np.pi, np.pi))
        edges = yaw + np.array([0.497, -0.497]) + rng.normal(0.0, 1e-12, (100, 2))
        period = np.array([-2, -1, 0, 1, 2])[:, None] * two_pi + yaw - np.pi + np.array([0.0, 1e-15, -1e-15])
        bearing = np.concatenate([
            rng.uniform(-np.pi, np.pi, 2000),
            edges.ravel(), np.nextafter(edges.ravel(), 10.0), np.nextafter(edges.ravel(), -10.0),
            period.ravel(),
        ])  # fmt: skip
        for limit in (0.497, np.pi - 1e-9):
            out = np.zeros(len(bearing) + 3, bool)
            flat = np.arange(len(bearing)) + 3
            mark_in_cone(out, flat, bearing, yaw, limit)
            assert not out[:3].any()
            np.testing.assert_array_equal(out[3:], in_cone_reference(bearing, yaw, limit))
    # hand-computed: yaw 0, a 0.5 rad half angle
    out = np.zeros(4, bool)
    mark_in_cone(out, np.arange(4), np.array([0.0, 0.49, 0.51, np.pi]), 0.0, 0.5)
    assert out.tolist() == [True, True, False, False]


@pytest.mark.parametrize("dtype", [np.float64, np.float32, np.int64])
def test_the_expert_norm_is_numpys_bit_for_bit(dtype: type) -> None:
    rng = np.random.default_rng(6)
    for n in (2, 3):
        for v in (rng.normal(size=(3000, n)) * 10.0).astype(dtype):
            assert _norm(v) == float(np.linalg.norm(v))


def test_the_expert_flies_the_same_actions_with_the_numpy_references() -> None:
    """The compiled loops change the expert's speed, not its flight: one validation episode flown twice,
    the second with every compiled loop's numpy reference (kernels.numpy_references), gives the same
    actions, bit for bit."""
    env = gym.make("falter_gym/Rooms-v0")
    expert = FalterExpert.from_env(env)

    def fly(steps: int = 250) -> np.ndarray:
        obs, _ = env.reset(seed=1_500_000)
        memory, actions = expert.new_memory(0), []
        for _ in range(steps):
            action = expert.plan(obs["depth"], obs["state"], memory).action
            actions.append(action)
            obs, _, terminated, truncated, _ = env.step(action)
            if terminated or truncated:
                break
        return np.array(actions)

    compiled = fly()
    with numpy_references():
        reference = fly()
    env.close()
    assert len(compiled) > 100
    np.testing.assert_array_equal(compiled, reference)


@pytest.mark.parametrize("skip_near", [0.900001, None])
def test_compiled_frame_mapping_equals_the_reference(skip_near: float | None) -> None:
    """One frame's pixels placed, wall-tested and counted in one compiled pass: the same points returned and
    the same counts as the numpy reference (float32 readings, some at the clamped minimum, some off the map)."""
    from falter_gym.baselines.kernels import map_frame_points, map_frame_points_reference

    rng = np.random.default_rng(11)
    rays = np.dstack([rng.uniform(-0.6, 0.6, (24, 32)), rng.uniform(-0.4, 0.4, (24, 32)), np.ones((24, 32))])
    rays = rays[:, :, [2, 0, 1]]  # x forward, as the expert's camera-frame rays
    depth = rng.uniform(0.9, 3.0, (24, 32)).astype(np.float32)
    depth[:, :8] = np.float32(0.9)  # clamped pixels
    mask = rng.random((24, 32)) < 0.7
    maps = [ObstacleMap.empty(8.0, 0.1, (0.75, 1.5, 2.25), 0.25) for _ in range(3)]
    for m in maps:
        m.known = np.zeros(m.counts.shape[1:], bool)
        m.known[:, 45:47] = True  # a wall 0.5-0.7 m ahead along +x
    args = (np.array([0.1, 0.0, 0.05]), _tilt_matrix(0.05, -0.1), np.array([0.02, 0.3]), 0.2, 1.4, 0.15, 2.85)
    fast = map_frame_points(maps[0], rays, depth, mask, *args, skip_near, 10)
    slow = map_frame_points_reference(maps[1], rays, depth, mask, *args, skip_near, 10)
    np.testing.assert_array_equal(fast, slow)
    np.testing.assert_array_equal(maps[0].counts, maps[1].counts)
    map_frame_points_reference(maps[2], rays, depth, mask, *args, None, 10)  # every point counted
    total, kept = maps[2].counts.sum(), maps[1].counts.sum()
    assert total > 200 and (kept < total if skip_near else kept == total)  # the wall test drops some


def _tilt_matrix(roll: float, pitch: float) -> np.ndarray:
    cr, sr, cp, sp = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch)
    return np.array([[cp, sp * sr, sp * cr], [0.0, cr, -sr], [-sp, cp * sr, cp * cr]])


def test_compiled_wall_test_equals_the_reference() -> None:
    """Which rays meet a known cell before their point (``near_fill``'s test): the compiled loop and the
    numpy reference agree ray by ray, and a wall 0.5-0.7 m ahead on one side stops some rays but not all."""
    from falter_gym.baselines.kernels import rays_meet_known, rays_meet_known_reference

    rng = np.random.default_rng(5)
    points = np.column_stack([rng.uniform(0.9, 1.2, 400), rng.uniform(-0.6, 0.6, 400), rng.uniform(-0.4, 0.4, 400)])
    known = np.zeros((80, 80), bool)
    known[43:, 45:47] = True  # a wall 0.5-0.7 m ahead, left of y = 0.3 m only
    args = (np.array([0.1, 0.0, 0.05]), _tilt_matrix(0.05, -0.1), np.array([0.02, 0.3]), 0.2, known, 0.1, 10)
    fast, slow = rays_meet_known(points, *args), rays_meet_known_reference(points, *args)
    np.testing.assert_array_equal(fast, slow)
    assert 0 < fast.sum() < len(fast)


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_compiled_band_window_equals_the_map_window(seed: int) -> None:
    """The expert's compiled window (occupied, known and unseen cells of one band) gives the cells of
    ObstacleMap.window, with windows reaching off the map (off-map cells occupied)."""
    from falter_gym.baselines.kernels import band_window

    rng = np.random.default_rng(seed)
    omap = ObstacleMap.empty(4.0, 0.1, (1.5, 0.7), 0.25)
    omap.counts[:] = rng.integers(0, 4, omap.counts.shape)
    assert omap.seen is not None
    omap.seen[:] = rng.random(omap.seen.shape) < 0.6
    if seed % 2:
        omap.add_known(rng.uniform(-2.0, 2.0, (80, 2)))
    for centre in (np.zeros(2), rng.uniform(-2.5, 2.5, 2), np.array([1.95, -1.9])):
        for band, hits, unseen in ((0, 2, False), (1, 1, True), (0, 10**6, True)):
            fast, lo_fast = band_window(omap, band, centre, 7, hits, unseen)
            slow, lo_slow = omap.window(band, centre, 7, hits, unseen)
            np.testing.assert_array_equal(lo_fast, lo_slow)
            np.testing.assert_array_equal(fast, slow)
            assert 0 < slow.sum() < slow.size or not unseen


def test_compiled_nearest_free_cell_equals_the_reference() -> None:
    """Random grids: the same cell as the argwhere/argmin reference (the first in row-major order among
    equally near ones); hand-made: ties, and None on a full grid."""
    from falter_gym.baselines.kernels import nearest_free, nearest_free_reference

    rng = np.random.default_rng(5)
    for _ in range(200):
        grid = rng.random((21, 21)) < rng.uniform(0.3, 0.99)
        cell = (int(rng.integers(0, 21)), int(rng.integers(0, 21)))
        assert nearest_free(grid, cell) == nearest_free_reference(grid, cell)
    grid = np.ones((5, 5), bool)
    assert nearest_free(grid, (2, 2)) is None and nearest_free_reference(grid, (2, 2)) is None
    grid[2, 0] = grid[2, 4] = grid[0, 2] = False  # all 2 cells from the centre: the first row wins
    assert nearest_free(grid, (2, 2)) == (0, 2)


def test_compiled_tube_check_equals_the_reference_and_hand_computed_hits() -> None:
    """The swept-tube check: the compiled loop's first hit equals numpy's on random clouds; hand-computed,
    along +x from (1, 0, 0) with half axes 0.45 (y) and 0.2 (z): a point at x = 2 on the axis is 1 m along;
    0.4 m to the side it is inside, 0.5 m outside; 0.3 m above outside; behind the start or beyond the
    length never."""
    from falter_gym.baselines.kernels import tube_first_hit, tube_first_hit_reference

    u, horiz, vert = np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]), np.array([0.0, 0.0, 1.0])
    start = np.array([1.0, 0.0, 0.0])

    def hit(*pts: tuple[float, float, float], length: float = 2.2) -> float:
        p = np.array(pts, float)
        fast = tube_first_hit(p, start, u, horiz, vert, 0.45, 0.2, length)
        assert fast == tube_first_hit_reference(p, start, u, horiz, vert, 0.45, 0.2, length)
        return fast

    assert hit((2.0, 0.0, 0.0)) == pytest.approx(1.0)
    assert hit((2.5, 0.4, 0.0), (2.0, 0.5, 0.0)) == pytest.approx(1.5)
    assert hit((2.0, 0.0, 0.3)) == 2.2
    assert hit((0.5, 0.0, 0.0), (3.5, 0.0, 0.0)) == 2.2
    assert hit((3.5, 0.0, 0.0), length=3.0) == pytest.approx(2.5)
    rng = np.random.default_rng(9)
    for _ in range(50):
        cloud = rng.uniform(-1.0, 3.0, (300, 3))
        d = rng.normal(size=3)
        d /= np.linalg.norm(d)
        h = np.array([-d[1], d[0], 0.0]) / np.hypot(d[0], d[1])
        v = np.cross(d, h)
        s = rng.uniform(-0.5, 0.5, 3)
        assert tube_first_hit(cloud, s, d, h, v, 0.45, 0.2, 2.2) == tube_first_hit_reference(
            cloud, s, d, h, v, 0.45, 0.2, 2.2
        )
