"""Tests of falter_gym.planning.astar3d (situational 3D A* of ch. 6.2)."""

import itertools

import numpy as np
import pytest
from scipy.sparse import lil_matrix
from scipy.sparse.csgraph import dijkstra

from falter_gym.planning import (
    astar_graph,
    camera_to_pixels,
    free_nodes,
    layer_depths,
    node_grid,
    node_min_depth,
    node_points,
    plan_path_3d,
)
from falter_gym.planning.astar3d import _goal_index, _neighbours, node_min_depth_reference
from falter_gym.planning.depth import FAR_EPS_M

W, H, RECT = 64, 48, (15, 5)


def _path_cost(points: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(points, axis=0), axis=1).sum())


def test_astar_graph_on_a_small_weighted_graph() -> None:
    edges = {"s": [("a", 1.0), ("b", 4.0)], "a": [("b", 1.0), ("g", 5.0)], "b": [("g", 1.0)], "g": []}
    assert astar_graph("s", "g", lambda n: edges[n], lambda n: 0.0) == ["s", "a", "b", "g"]
    assert astar_graph("g", "s", lambda n: edges[n], lambda n: 0.0) is None
    assert astar_graph("s", "s", lambda n: edges[n], lambda n: 0.0) == ["s"]


def test_layer_depths() -> None:
    np.testing.assert_allclose(layer_depths(0.9, 3.0, 0.3), [0.9, 1.2, 1.5, 1.8, 2.1, 2.4, 2.7, 3.0])
    np.testing.assert_allclose(layer_depths(0.9, 3.0, 5.0), [0.9, 3.0])
    with pytest.raises(ValueError):
        layer_depths(3.0, 0.9, 0.3)


def test_node_grid_is_centred_and_inside_the_image() -> None:
    grid = node_grid((W, H), RECT)
    np.testing.assert_array_equal(grid.x0, [9, 24, 39])
    np.testing.assert_array_equal(grid.y0, np.arange(1, 42, 5))
    assert grid.centre == (1, 4)
    assert grid.u[1] == 31.0 and grid.v[4] == 23.0
    fine = node_grid((W, H), RECT, stride_wh=(5, 5))
    assert fine.x0.min() >= 0 and fine.x0.max() + 15 <= W and 24 in fine.x0


def test_node_min_depth_ignores_saturated_pixels() -> None:
    depth = np.full((H, W), 3.0)
    depth[22, 30] = 1.7
    depth[1, 9] = np.nan
    grid = node_grid((W, H), RECT)
    nearest = node_min_depth(depth, grid)
    assert nearest[4, 1] == pytest.approx(1.7)
    assert nearest[0, 0] == pytest.approx(0.9)
    assert np.isinf(np.delete(nearest.ravel(), [0, 4 * 3 + 1])).all()


@pytest.mark.parametrize("stride", [None, (7, 3)])
def test_node_min_depth_is_the_minimum_over_each_node_rectangle(stride: tuple[int, int] | None) -> None:
    """Against the definition, by brute force over every node (the thesis grid and an overlapping one)."""
    rng = np.random.default_rng(3)
    depth = rng.uniform(0.9, 3.5, (H, W))
    grid = node_grid((W, H), RECT, stride)
    nearest = node_min_depth(depth, grid)
    w, h = RECT
    for i, y in enumerate(grid.y0):
        for j, x in enumerate(grid.x0):
            window = depth[y : y + h, x : x + w]
            expected = np.where(window >= 3.0 - FAR_EPS_M, np.inf, window).min()
            assert nearest[i, j] == pytest.approx(float(np.float32(expected)))


def test_free_scene_flies_straight_ahead() -> None:
    path = plan_path_3d(np.full((H, W), 3.0), (31, 23), RECT)
    assert path is not None and path.shape == (8, 3)
    np.testing.assert_allclose(path[:, 0], layer_depths())
    uv = camera_to_pixels(path, W, H)
    np.testing.assert_allclose(uv, np.tile([31.0, 23.0], (8, 1)), atol=1e-9)
    assert _path_cost(path) == pytest.approx(np.linalg.norm(path[-1] - path[0]))


def test_path_goes_around_an_obstacle_to_the_target() -> None:
    depth = np.full((H, W), 3.0)
    depth[:, :39] = 1.6  # a wall at 1.6 m everywhere but the right node column
    path = plan_path_3d(depth, (46, 23), RECT)
    assert path is not None
    assert path[0][0] == pytest.approx(0.9) and path[-1][0] == pytest.approx(3.0)
    uv = camera_to_pixels(path, W, H)
    assert uv[-1] == pytest.approx([46.0, 23.0])
    # Every node beyond the wall's reach lies in the free right column.
    assert (uv[path[:, 0] >= 1.6 - 0.25 - 1e-9, 0] == 46.0).all()
    assert np.all(np.diff(path[:, 0]) >= -1e-12)


def test_blocked_start_or_goal_gives_none() -> None:
    near = np.full((H, W), 3.0)
    near[20:28, 25:38] = 0.9
    assert plan_path_3d(near, (31, 23), RECT) is None
    assert plan_path_3d(np.full((H, W), 1.0), (31, 23), RECT) is None


def test_goal_snapping() -> None:
    depth = np.full((H, W), 3.0)
    depth[21:26, 24:39] = 2.5  # only the centre node is blocked, from 2.25 m on
    assert plan_path_3d(depth, (31, 23), RECT, snap_goal=False) is None
    path = plan_path_3d(depth, (31, 23), RECT)
    assert path is not None
    end = camera_to_pixels(path[-1], W, H)
    assert np.abs(end - [31.0, 23.0]).max() <= 15.0 and not np.allclose(end, [31.0, 23.0])


def test_margin_blocks_nodes_in_front_of_obstacles() -> None:
    depth = np.full((H, W), 3.0)
    depth[:, :] = 1.4
    depth[:, 39:] = 3.0
    assert plan_path_3d(depth, (46, 23), RECT, margin_m=0.0) is not None
    grid = node_grid((W, H), RECT)
    nearest = node_min_depth(depth, grid)
    assert free_nodes(nearest, layer_depths(), margin_m=0.0)[1, 4, 1]  # layer 1.2 m, 1.4 > 1.2
    assert not free_nodes(nearest, layer_depths(), margin_m=0.25)[1, 4, 1]  # 1.4 <= 1.45


def _random_depth(rng: np.random.Generator) -> np.ndarray:
    depth = np.full((H, W), 3.0)
    for _ in range(rng.integers(1, 6)):
        y, x = rng.integers(0, H), rng.integers(0, W)
        depth[y : y + rng.integers(3, 20), x : x + rng.integers(3, 25)] = rng.uniform(0.95, 2.9)
    return depth


def test_astar3d_cost_equals_dijkstra_on_the_node_graph() -> None:
    rng = np.random.default_rng(11)
    grid = node_grid((W, H), RECT, stride_wh=(8, 5))
    depths = layer_depths()
    points = node_points(grid, depths)
    last = len(depths) - 1
    found = unreachable = 0
    for _ in range(30):
        depth = _random_depth(rng)
        free = free_nodes(node_min_depth(depth, grid), depths)
        target = (float(rng.uniform(0, W)), float(rng.uniform(0, H)))
        path = plan_path_3d(depth, target, RECT, stride_wh=(8, 5), snap_goal=False)
        start = (grid.centre[0], grid.centre[1], 0)
        goal = (*_goal_index(grid, target), last)
        if not (free[0, start[1], start[0]] and free[last, goal[1], goal[0]]):
            assert path is None
            continue
        # Reference: Dijkstra over the same node graph, built explicitly.
        nodes = list(itertools.product(range(free.shape[2]), range(free.shape[1]), range(free.shape[0])))
        index = {n: i for i, n in enumerate(nodes)}
        graph = lil_matrix((len(nodes), len(nodes)))
        neighbours = _neighbours(free, points)
        for n in nodes:
            if free[n[2], n[1], n[0]]:
                for m, cost in neighbours(n):
                    graph[index[n], index[m]] = cost
        best = dijkstra(graph.tocsr(), indices=index[start])[index[goal]]
        if path is None:
            assert np.isinf(best)
            unreachable += 1
            continue
        found += 1
        assert _path_cost(path) == pytest.approx(best)
        np.testing.assert_allclose(path[0], points[0, start[1], start[0]])
        np.testing.assert_allclose(path[-1], points[last, goal[1], goal[0]])
    assert found >= 10


def test_free_goal_behind_a_near_barrier_is_unreachable() -> None:
    depth = np.full((H, W), 3.0)
    depth[:, 40:48] = 0.95  # a near vertical pole isolates the right-most node column
    grid = node_grid((W, H), RECT, stride_wh=(8, 5))
    np.testing.assert_array_equal(grid.x0, [0, 8, 16, 24, 32, 40, 48])
    free = free_nodes(node_min_depth(depth, grid), layer_depths())
    assert free[-1, :, 6].all() and not free[:, :, 4:6].any()
    assert plan_path_3d(depth, (55, 23), RECT, stride_wh=(8, 5), snap_goal=False) is None
    assert plan_path_3d(depth, (10, 23), RECT, stride_wh=(8, 5)) is not None


def test_compiled_node_minima_equal_the_numpy_reference() -> None:
    """node_min_depth's compiled pass gives the reference's minima bit for bit: NaN pixels (as the near
    depth), pixels at and just below the saturation threshold in float32, overlapping and disjoint nodes,
    a near depth beyond the threshold (NaN then counts as nothing within range)."""
    rng = np.random.default_rng(0)
    for trial in range(120):
        h_img, w_img = int(rng.integers(10, 90)), int(rng.integers(10, 120))
        depth = rng.uniform(0.5, 3.5, (h_img, w_img)).astype(np.float32 if trial % 2 else np.float64)
        depth[rng.random(depth.shape) < 0.05] = np.nan
        depth[rng.random(depth.shape) < 0.05] = np.float32(3.0 - FAR_EPS_M)
        depth[rng.random(depth.shape) < 0.05] = np.nextafter(np.float32(3.0 - FAR_EPS_M), np.float32(0.0))
        rect = (int(rng.integers(1, w_img // 2 + 1)), int(rng.integers(1, h_img // 2 + 1)))
        stride = None if trial % 3 else (int(rng.integers(1, rect[0] + 1)), int(rng.integers(1, rect[1] + 1)))
        grid = node_grid((w_img, h_img), rect, stride)
        far, near = (3.0, 0.9) if trial % 4 else (2.4, 3.5)
        fast = node_min_depth(depth, grid, far, near)
        np.testing.assert_array_equal(fast, node_min_depth_reference(depth, grid, far, near))
    # hand-computed, one 2x2 node: NaN reads as the near 0.9 m, 3.0 m (saturated) as nothing
    one = node_grid((2, 2), (2, 2))
    assert node_min_depth(np.array([[1.0, np.nan], [0.95, 2.5]]), one, 3.0, 0.9)[0, 0] == np.float32(0.9)
    assert node_min_depth(np.array([[3.0, 2.0], [3.0, 3.0]]), one, 3.0, 0.9)[0, 0] == 2.0
    assert np.isinf(node_min_depth(np.full((2, 2), 3.0), one, 3.0, 0.9)[0, 0])
