"""Tests of falter_gym.planning.grid (2D A*, inflation, line of sight, string pulling)."""

import itertools
import math

import numpy as np
import pytest
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from falter_gym.planning import astar, inflate, line_of_sight, path_length, segment_cells, simplify_path

SQRT2 = math.sqrt(2.0)


def _grid(rows: list[str]) -> np.ndarray:
    """Grid from strings, ``#`` = occupied."""
    return np.array([[ch == "#" for ch in row] for row in rows], dtype=bool)


def _dijkstra_costs(occ: np.ndarray, start: tuple[int, int]) -> np.ndarray:
    """Shortest 8-connected costs from ``start`` with the same no-corner-cutting rule, ``(rows, cols)``."""
    rows, cols = occ.shape
    src, dst, weight = [], [], []
    for r in range(rows):
        for c in range(cols):
            if occ[r, c]:
                continue
            for dr in (-1, 0, 1):
                for dc in (-1, 0, 1):
                    nr, nc = r + dr, c + dc
                    if (dr, dc) == (0, 0) or not (0 <= nr < rows and 0 <= nc < cols) or occ[nr, nc]:
                        continue
                    if dr and dc and (occ[r + dr, c] or occ[r, c + dc]):
                        continue
                    src.append(r * cols + c)
                    dst.append(nr * cols + nc)
                    weight.append(SQRT2 if dr and dc else 1.0)
    graph = coo_matrix((weight, (src, dst)), shape=(rows * cols, rows * cols)).tocsr()
    return dijkstra(graph, indices=start[0] * cols + start[1]).reshape(rows, cols)


def _assert_valid_path(occ: np.ndarray, path: list[tuple[int, int]]) -> None:
    for (r, c), (nr, nc) in itertools.pairwise(path):
        dr, dc = nr - r, nc - c
        assert max(abs(dr), abs(dc)) == 1 and not occ[nr, nc]
        if dr and dc:
            assert not occ[r + dr, c] and not occ[r, c + dc]


def test_astar_cost_equals_dijkstra_on_random_grids() -> None:
    rng = np.random.default_rng(2024)
    reachable = 0
    for _ in range(60):
        shape = (int(rng.integers(5, 20)), int(rng.integers(5, 20)))
        occ = rng.random(shape) < rng.uniform(0.1, 0.45)
        free = np.argwhere(~occ)
        if len(free) < 2:
            continue
        start, goal = (tuple(int(v) for v in free[i]) for i in rng.choice(len(free), 2, replace=False))
        path = astar(occ, start, goal)
        best = _dijkstra_costs(occ, start)[goal]
        if np.isinf(best):
            assert path is None
            continue
        reachable += 1
        assert path is not None and path[0] == start and path[-1] == goal
        _assert_valid_path(occ, path)
        assert path_length(path) == pytest.approx(best)
    assert reachable >= 30


def test_astar_golden_open_diagonal() -> None:
    occ = _grid(["...", "...", "..."])
    assert astar(occ, (0, 0), (2, 2)) == [(0, 0), (1, 1), (2, 2)]
    assert path_length(astar(occ, (0, 0), (2, 2))) == pytest.approx(2 * SQRT2)


def test_astar_golden_wall_with_gap() -> None:
    occ = _grid(
        [
            ".....",
            "####.",
            ".....",
        ]
    )
    # The diagonals around the wall's end would cut the corner of (1, 3), so the path goes square.
    path = astar(occ, (0, 0), (2, 0))
    assert path == [(0, 0), (0, 1), (0, 2), (0, 3), (0, 4), (1, 4), (2, 4), (2, 3), (2, 2), (2, 1), (2, 0)]
    assert path_length(path) == pytest.approx(10.0)


def test_astar_golden_no_corner_cutting() -> None:
    assert astar(_grid([".#", "#."]), (0, 0), (1, 1)) is None
    assert astar(_grid(["..", "#."]), (0, 0), (1, 1)) == [(0, 0), (0, 1), (1, 1)]


def test_astar_golden_degenerate_ends() -> None:
    occ = _grid(["..", ".#"])
    assert astar(occ, (0, 0), (0, 0)) == [(0, 0)]
    assert astar(occ, (0, 0), (1, 1)) is None  # goal occupied
    assert astar(occ, (1, 1), (0, 0)) is None  # start occupied
    assert astar(occ, (0, 0), (5, 5)) is None  # goal off the grid
    assert astar(occ, (0, 0), (-1, 0)) is None
    assert astar(occ, (np.int64(0), 0.0), (1, 0)) == [(0, 0), (1, 0)]
    assert astar(_grid([".#."]), (0, 0), (0, 2)) is None


def test_inflate_disc() -> None:
    occ = np.zeros((5, 5), dtype=bool)
    occ[2, 2] = True
    grown = inflate(occ, 1.0)
    assert grown.sum() == 5 and grown[1, 2] and not grown[1, 1]
    assert inflate(occ, 1.5).sum() == 9
    np.testing.assert_array_equal(inflate(occ, 0.0), occ)


def test_segment_cells_matches_dense_sampling() -> None:
    rng = np.random.default_rng(5)
    for _ in range(60):
        a = (int(rng.integers(0, 30)), int(rng.integers(0, 30)))
        b = (int(rng.integers(0, 30)), int(rng.integers(0, 30)))
        t = np.linspace(0.0, 1.0, 20001)
        pts = np.array(a) + t[:, None] * (np.array(b) - np.array(a))
        off_lines = (np.abs((pts + 0.5) - np.round(pts + 0.5)) > 1e-7).all(axis=1)
        sampled = {tuple(c) for c in np.floor(pts[off_lines] + 0.5).astype(int)}
        exact = {tuple(int(v) for v in c) for c in segment_cells(a, b)}
        assert sampled <= exact
        # Anything beyond the sampled cells must come from a grid vertex the segment passes through.
        for cell in exact - sampled:
            assert any(max(abs(cell[0] - s[0]), abs(cell[1] - s[1])) == 1 for s in sampled)


def test_line_of_sight_golden() -> None:
    occ = np.zeros((25, 25), dtype=bool)
    assert line_of_sight(occ, (0, 0), (24, 23))
    occ[1, 0] = True  # clipped by the segment near its start: quarter-cell sampling missed it
    assert not line_of_sight(occ, (0, 0), (24, 23))
    corner = _grid([".#", ".."])
    assert not line_of_sight(corner, (0, 0), (1, 1))  # through a vertex of an occupied cell
    assert line_of_sight(corner, (0, 0), (1, 0))
    assert not line_of_sight(corner, (0, 0), (0, 5))  # off the grid


def test_simplify_path_keeps_line_of_sight() -> None:
    rng = np.random.default_rng(9)
    for _ in range(20):
        occ = rng.random((20, 20)) < 0.25
        occ[0, 0] = occ[19, 19] = False
        path = astar(occ, (0, 0), (19, 19))
        if path is None:
            continue
        short = simplify_path(occ, path)
        assert short[0] == path[0] and short[-1] == path[-1] and len(short) <= len(path)
        assert all(line_of_sight(occ, p, q) for p, q in itertools.pairwise(short))
        assert path_length(short) <= path_length(path) + 1e-9
