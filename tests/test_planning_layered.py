"""Tests of falter_gym.planning.layered (A* across height layers) and its compiled port."""

import itertools
import math

import numpy as np
import pytest
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from falter_gym.envs import gridsearch
from falter_gym.planning import layered_astar, layered_cost

SQRT2 = math.sqrt(2.0)


def _layers(*rows: list[str]) -> np.ndarray:
    """Layers from strings, ``#`` = occupied."""
    return np.array([[[ch == "#" for ch in row] for row in layer] for layer in rows], dtype=bool)


def _dijkstra_costs(occ: np.ndarray, transit: np.ndarray, start: tuple[int, int, int], climb: np.ndarray) -> np.ndarray:
    """Shortest costs ``(L, rows, cols)`` from ``start`` over the same moves, by scipy's Dijkstra."""
    layers, rows, cols = occ.shape
    index = np.arange(occ.size).reshape(occ.shape)
    src, dst, weight = [], [], []
    for lay, r, c in itertools.product(range(layers), range(rows), range(cols)):
        if occ[lay, r, c]:
            continue
        for dr, dc in itertools.product((-1, 0, 1), repeat=2):
            nr, nc = r + dr, c + dc
            if (dr, dc) == (0, 0) or not (0 <= nr < rows and 0 <= nc < cols) or occ[lay, nr, nc]:
                continue
            if dr and dc and (occ[lay, r + dr, c] or occ[lay, r, c + dc]):
                continue
            src.append(index[lay, r, c])
            dst.append(index[lay, nr, nc])
            weight.append(SQRT2 if dr and dc else 1.0)
        for d in (-1, 1):
            nl = lay + d
            if 0 <= nl < layers and not occ[nl, r, c] and transit[lay, r, c] and transit[nl, r, c]:
                src.append(index[lay, r, c])
                dst.append(index[nl, r, c])
                weight.append(max(float(climb[min(lay, nl)]), 1e-12))  # (csgraph drops explicit zeros)
    graph = coo_matrix((weight, (src, dst)), shape=(occ.size, occ.size)).tocsr()
    return dijkstra(graph, indices=int(index[start])).reshape(occ.shape)


def _assert_valid(occ: np.ndarray, transit: np.ndarray, path: list[tuple[int, int, int]]) -> None:
    for (l0, r0, c0), (l1, r1, c1) in itertools.pairwise(path):
        assert not occ[l1, r1, c1]
        if l0 != l1:
            assert abs(l1 - l0) == 1 and (r0, c0) == (r1, c1) and transit[l0, r0, c0] and transit[l1, r1, c1]
        else:
            dr, dc = r1 - r0, c1 - c0
            assert max(abs(dr), abs(dc)) == 1
            if dr and dc:
                assert not occ[l0, r0 + dr, c0] and not occ[l0, r0, c0 + dc]


def test_a_wall_in_one_layer_is_passed_in_the_other_where_the_height_may_change() -> None:
    occ = _layers(["..#.."], ["....."])
    transit = np.zeros_like(occ)
    transit[:, 0, 1] = True  # the only cell where the height may change
    path = layered_astar(occ, transit, (0, 0, 0), (0, 4), np.array([2.0]))
    # By hand: one step, the climb at column 1, three steps on in the upper layer: 1 + 2 + 3 = 6.
    assert path == [(0, 0, 0), (0, 0, 1), (1, 0, 1), (1, 0, 2), (1, 0, 3), (1, 0, 4)]
    assert layered_cost(path, np.array([2.0])) == pytest.approx(6.0)


def test_without_a_transit_cell_the_wall_blocks_and_a_free_layer_needs_no_climb() -> None:
    occ = _layers(["..#.."], ["....."])
    assert layered_astar(occ, np.zeros_like(occ), (0, 0, 0), (0, 4), np.array([2.0])) is None
    # Started in the free layer, the path stays in it (a climb costs, a goal in any layer counts).
    path = layered_astar(occ, np.ones_like(occ), (1, 0, 0), (0, 4), np.array([2.0]))
    assert path == [(1, 0, c) for c in range(5)]


def test_a_height_change_passes_through_the_layer_between() -> None:
    # Layers 0 and 1 are closed at column 2, layer 1 also at column 1 of row 0: the changes from 0 to 2
    # happen at one cell, through layer 1, and not at (0, 1).
    occ = _layers(["..#..", "..#.."], [".##..", "..#.."], ["....."] * 2)
    transit = np.ones_like(occ)
    path = layered_astar(occ, transit, (0, 0, 0), (0, 4), np.array([1.0, 1.0]))
    assert path is not None
    _assert_valid(occ, transit, path)
    climbs = [(a, b) for a, b in itertools.pairwise(path) if a[0] != b[0]]
    assert [b[0] for _, b in climbs] == [1, 2]
    assert all(a[1:] != (0, 1) for a, _ in climbs)


def test_layered_cost_equals_dijkstra_on_random_layered_grids() -> None:
    rng = np.random.default_rng(77)
    reachable = 0
    for _ in range(60):
        layers = int(rng.integers(1, 4))
        shape = (layers, int(rng.integers(4, 12)), int(rng.integers(4, 12)))
        occ = rng.random(shape) < rng.uniform(0.1, 0.5)
        transit = rng.random(shape) < rng.uniform(0.2, 1.0)
        climb = rng.uniform(0.0, 4.0, layers - 1)
        free = np.argwhere(~occ)
        if len(free) < 2:
            continue
        start = tuple(int(v) for v in free[rng.integers(len(free))])
        goal = tuple(int(v) for v in rng.integers(0, shape[1:]))
        want = _dijkstra_costs(occ, transit, start, climb)[:, goal[0], goal[1]].min()
        path = layered_astar(occ, transit, start, goal, climb)
        if not np.isfinite(want):
            assert path is None
            continue
        reachable += 1
        assert path is not None and path[0] == start and path[-1][1:] == goal
        _assert_valid(occ, transit, path)
        assert layered_cost(path, climb) == pytest.approx(want, abs=1e-6)
        assert gridsearch.layered_astar(occ, transit, start, goal, climb) == path  # the compiled port: same nodes
    assert reachable >= 30


@pytest.mark.parametrize(
    ("transit_shape", "climb", "match"),
    [((2, 3, 3), [-1.0], "climb_cost"), ((2, 3, 3), [1.0, 1.0], "climb_cost"), ((1, 3, 3), [1.0], "transit")],
)
def test_bad_layered_input_names_the_argument(transit_shape: tuple[int, ...], climb: list[float], match: str) -> None:
    occ = np.zeros((2, 3, 3), bool)
    with pytest.raises(ValueError, match=match):
        layered_astar(occ, np.ones(transit_shape, bool), (0, 0, 0), (2, 2), np.array(climb))
    with pytest.raises(ValueError, match=match):
        gridsearch.layered_astar(occ, np.ones(transit_shape, bool), (0, 0, 0), (2, 2), np.array(climb))
