"""The expert's compiled seen-space marking equals its numpy reference (falter_gym.baselines.kernels)."""

import numpy as np
import pytest

from falter_gym.baselines.kernels import mark_ray_stretches, mark_ray_stretches_reference


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_compiled_marking_marks_the_same_cells_as_the_reference(seed: int) -> None:
    rng = np.random.default_rng(seed)
    bands, rays, n = 3, 200, 40
    rays_xy = rng.normal(size=(rays, 2))
    t_lo = rng.uniform(-0.5, 2.0, size=(bands, rays))
    t_hi = t_lo + rng.uniform(-0.5, 2.5, size=(bands, rays))  # some stretches empty
    t_hi[0, :10] = np.inf  # level rays inside a band: open-ended
    t_lo[1, :10] = np.inf  # and never inside one
    steps = np.arange(0.0, 3.0 + 1e-9, 0.1)
    origin, offset = rng.uniform(-1.0, 1.0, 2), np.array([0.25, -0.02])
    yaw = float(rng.uniform(-np.pi, np.pi))
    fast, slow = np.zeros((bands, n, n), bool), np.zeros((bands, n, n), bool)
    mark_ray_stretches(fast, origin, offset, rays_xy, t_lo, t_hi, steps, yaw, 0.1)
    mark_ray_stretches_reference(slow, origin, offset, rays_xy, t_lo, t_hi, steps, yaw, 0.1)
    assert slow.sum() > 100  # the case is not trivial: many cells, some rays leave the map
    np.testing.assert_array_equal(fast, slow)


def test_a_level_ray_marks_the_cells_it_crosses() -> None:
    """Hand-computed: one ray along +x from the origin, yaw 0, 1 m stretch -> cells x = 0.0 .. 1.0."""
    seen = np.zeros((1, 10, 10), bool)
    steps = np.arange(0.0, 3.0 + 1e-9, 0.1)
    mark_ray_stretches(
        seen, np.zeros(2), np.zeros(2), np.array([[1.0, 0.0]]), np.array([[0.0]]), np.array([[1.0]]), steps, 0.0, 0.2
    )
    # cells of 0.2 m, the grid's centre cell is 5: x in [0, 1.0] covers columns 5..10 -> 5..9 on the map
    assert seen[0, 5].nonzero()[0].tolist() == [5, 6, 7, 8, 9]
    assert seen.sum() == 5


def test_compiled_point_counts_equal_obstacle_map_add_points() -> None:
    from falter_gym.baselines.kernels import count_points
    from falter_gym.planning.obstacle_map import ObstacleMap

    rng = np.random.default_rng(4)
    pts = np.column_stack([rng.uniform(-2.5, 2.5, (3000, 2)), rng.uniform(0.0, 3.0, 3000)])  # some off the map
    pts[:50] = pts[50:100]  # repeated points: several hits per cell
    fast, slow = (ObstacleMap.empty(4.0, 0.1, (1.5, 0.7, 2.3), 0.25) for _ in range(2))
    count_points(fast, pts)
    slow.add_points(pts)
    assert slow.counts.max() >= 2 and slow.counts.sum() > 500
    np.testing.assert_array_equal(fast.counts, slow.counts)
