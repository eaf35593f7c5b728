"""2D occupancy-grid path finding (thesis ch. 6.2 eq. 6.1-6.3 and ch. 8 long-term planner).

Grids are boolean numpy arrays indexed ``[row, col]``; ``True`` marks an occupied cell.
Cells are unit squares: costs are in cells, multiply by the resolution [m/cell] for metres.
"""

from __future__ import annotations

import functools
import heapq
import math

import cv2
import numpy as np

Cell = tuple[int, int]

_NEIGHBOURS: tuple[tuple[int, int, float], ...] = (
    (-1, 0, 1.0),
    (1, 0, 1.0),
    (0, -1, 1.0),
    (0, 1, 1.0),
    (-1, -1, math.sqrt(2.0)),
    (-1, 1, math.sqrt(2.0)),
    (1, -1, math.sqrt(2.0)),
    (1, 1, math.sqrt(2.0)),
)


def inflate(occupancy: np.ndarray, radius_cells: float) -> np.ndarray:
    """Grow occupied cells by a disc of ``radius_cells`` [cells] (configuration-space obstacles).

    A free cell becomes occupied when the centre of an occupied cell lies within ``radius_cells``
    of its centre. ``radius_cells <= 0`` returns a copy.
    """
    occ = np.asarray(occupancy, dtype=bool)
    if radius_cells <= 0:
        return occ.copy()
    cells = np.ascontiguousarray(occ).view(np.uint8)
    grown = cv2.dilate(cells, disc_kernel(float(radius_cells)), borderType=cv2.BORDER_CONSTANT, borderValue=0)
    return grown.view(bool)


@functools.lru_cache(maxsize=64)
def disc_kernel(radius_cells: float) -> np.ndarray:
    """The structuring element of :func:`inflate` (``uint8``, read-only): the cells whose centre lies within
    ``radius_cells`` [cells] of the centre cell; cached, as planners and world generation inflate with a
    handful of radii."""
    r = math.floor(radius_cells)
    yy, xx = np.mgrid[-r : r + 1, -r : r + 1]
    kernel = ((yy**2 + xx**2) <= radius_cells**2).astype(np.uint8)
    kernel.flags.writeable = False
    return kernel


def astar(occupancy: np.ndarray, start: Cell, goal: Cell) -> list[Cell] | None:
    """Shortest 8-connected path on a 2D grid with A* (Euclidean G and H costs, eq. 6.1-6.3).

    Diagonal moves may not cut an occupied corner (both orthogonal neighbours must be free).

    Args:
        occupancy: ``(rows, cols)`` bool, True = occupied.
        start: ``(row, col)`` start cell [cells].
        goal: ``(row, col)`` goal cell [cells].

    Returns:
        The list of cells from ``start`` to ``goal`` inclusive, or ``None`` if the goal is unreachable
        or either end lies in an occupied cell or off the grid.
    """
    occ = np.asarray(occupancy, dtype=bool)
    rows, cols = occ.shape
    start = (int(start[0]), int(start[1]))
    goal = (int(goal[0]), int(goal[1]))
    for r, c in (start, goal):
        if not (0 <= r < rows and 0 <= c < cols) or occ[r, c]:
            return None
    g = np.full(occ.shape, np.inf)
    parent = np.full((*occ.shape, 2), -1, dtype=np.int64)
    closed = np.zeros(occ.shape, dtype=bool)
    g[start] = 0.0
    gr, gc = goal
    heap: list[tuple[float, float, int, int]] = [(math.hypot(start[0] - gr, start[1] - gc), 0.0, *start)]
    while heap:
        _, g_cur, r, c = heapq.heappop(heap)
        if closed[r, c]:
            continue
        closed[r, c] = True
        if (r, c) == goal:
            path = [goal]
            while path[-1] != start:
                pr, pc = parent[path[-1]]
                path.append((int(pr), int(pc)))
            return path[::-1]
        for dr, dc, step in _NEIGHBOURS:
            nr, nc = r + dr, c + dc
            if not (0 <= nr < rows and 0 <= nc < cols) or occ[nr, nc] or closed[nr, nc]:
                continue
            if dr and dc and (occ[r + dr, c] or occ[r, c + dc]):
                continue
            g_new = g_cur + step
            if g_new < g[nr, nc]:
                g[nr, nc] = g_new
                parent[nr, nc] = (r, c)
                heapq.heappush(heap, (g_new + math.hypot(nr - gr, nc - gc), g_new, nr, nc))
    return None


def path_length(path: list[Cell] | np.ndarray) -> float:
    """Euclidean length of a cell path [cells]."""
    pts = np.asarray(path, dtype=float)
    if len(pts) < 2:
        return 0.0
    return float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())


def _touched_cells(a: Cell, b: Cell) -> tuple[np.ndarray, np.ndarray]:
    """Rows and columns of the cells :func:`segment_cells` returns, possibly with duplicates."""
    (r0, c0), (r1, c1) = (int(a[0]), int(a[1])), (int(b[0]), int(b[1]))
    dr, dc = r1 - r0, c1 - c0
    # The grid line between rows k and k+1 lies at r = k + 1/2; the segment crosses it at
    # t = (2k + 1 - 2 r0) / (2 dr); likewise for columns.
    row_lines = np.arange(min(r0, r1), max(r0, r1))
    col_lines = np.arange(min(c0, c1), max(c0, c1))
    t_row = (2 * row_lines + 1 - 2 * r0) / (2 * dr) if dr else np.zeros(0)
    t_col = (2 * col_lines + 1 - 2 * c0) / (2 * dc) if dc else np.zeros(0)
    ts = np.unique(np.concatenate([[0.0, 1.0], t_row, t_col]))
    mid = 0.5 * (ts[:-1] + ts[1:])
    cells = [np.rint(np.stack([r0 + mid * dr, c0 + mid * dc], axis=1)).astype(np.int64)]
    if dr and dc:
        # At row line k the column is c0 + dc (2k + 1 - 2 r0) / (2 dr); it is a vertex when twice that
        # column, 2 c0 + dc (2k + 1 - 2 r0) / dr, is an odd integer.
        num = dc * (2 * row_lines + 1 - 2 * r0)
        whole = num % dr == 0
        twice_col = 2 * c0 + num[whole] // dr
        odd = twice_col % 2 == 1
        vr, vc = row_lines[whole][odd], (twice_col[odd] - 1) // 2
        for er, ec in ((0, 0), (1, 0), (0, 1), (1, 1)):
            cells.append(np.stack([vr + er, vc + ec], axis=1))
    touched = np.concatenate(cells)
    return touched[:, 0], touched[:, 1]


def segment_cells(a: Cell, b: Cell) -> np.ndarray:
    """All cells whose closed unit square the segment between cell centres ``a`` and ``b`` touches.

    Exact (no sampling): the cells crossed between consecutive grid-line crossings, plus all four cells
    around every grid vertex the segment passes through exactly. Vertex tests use integer arithmetic.

    Returns:
        ``(K, 2)`` int array of ``(row, col)`` cells [cells], ``a`` and ``b`` included, no duplicates.
    """
    rows, cols = _touched_cells(a, b)
    return np.unique(np.stack([rows, cols], axis=1), axis=0)


def line_of_sight(occupancy: np.ndarray, a: Cell, b: Cell) -> bool:
    """True if the straight segment between cell centres ``a`` and ``b`` touches no occupied cell.

    Exact and conservative (see :func:`segment_cells`): a segment through a grid vertex is blocked by
    any of the four cells meeting there, consistent with :func:`astar`'s no-corner-cutting rule.
    Endpoints off the grid give ``False``.
    """
    occ = np.asarray(occupancy, dtype=bool)
    rows, cols = occ.shape
    for r, c in (a, b):
        if not (0 <= int(r) < rows and 0 <= int(c) < cols):
            return False
    rr, cc = _touched_cells(a, b)
    return not bool(occ[rr, cc].any())


def simplify_path(occupancy: np.ndarray, path: list[Cell]) -> list[Cell]:
    """Drop intermediate cells while the straight segment stays collision-free (string pulling)."""
    if len(path) <= 2:
        return list(path)
    out = [path[0]]
    i = 0
    while i < len(path) - 1:
        j = len(path) - 1
        while j > i + 1 and not line_of_sight(occupancy, path[i], path[j]):
            j -= 1
        out.append(path[j])
        i = j
    return out
