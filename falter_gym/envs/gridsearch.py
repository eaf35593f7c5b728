"""Compiled 2D grid search for world generation: the same results as :func:`falter_gym.planning.astar`
and :func:`falter_gym.planning.simplify_path`, ~50x faster.

``planning`` keeps the readable pure-Python reference versions (numpy/opencv only, DESIGN.md); the env
calls these on every ``reset()`` (feasibility A*, route A*, string pulling on a 0.1 m grid), where the
Python versions cost ~30 ms. They are line-by-line ports and return *identical* cells (tested against the
references in ``tests/test_gridsearch.py``), so a seed gives the same world as before:

* A*: same neighbour order, same costs (``1`` and ``sqrt(2)`` per move, heuristic
  ``sqrt(dr^2 + dc^2)``, which equals Python's ``math.hypot`` for integer offsets), same no-corner-cutting
  rule. Heap entries ``(f, g, row, col)`` are all distinct (a cell is re-pushed only with a strictly
  smaller ``g``), so the pop order is the lexicographic order whatever heap implementation is used.
* Line of sight: the same grid-line crossing parameters, midpoints, rounding and vertex rule as
  ``planning.grid._touched_cells``, evaluated with the same floating-point operations.

Without numba the functions fall back to the ``planning`` references.
"""

from __future__ import annotations

import numpy as np

from falter_gym.planning import astar as _astar_reference
from falter_gym.planning import simplify_path as _simplify_reference

try:
    from numba import njit as _njit

    HAVE_NUMBA = True
except ImportError:  # pragma: no cover - exercised only where numba is missing
    HAVE_NUMBA = False

Cell = tuple[int, int]

_DR = np.array([-1, 1, 0, 0, -1, -1, 1, 1], dtype=np.int64)
_DC = np.array([0, 0, -1, 1, -1, 1, -1, 1], dtype=np.int64)


def _jit(fn):  # type: ignore[no-untyped-def]
    return _njit(cache=True, nogil=True)(fn) if HAVE_NUMBA else fn


@_jit
def _less(f, g, r, c, i, j):  # type: ignore[no-untyped-def]
    """Heap entry i < entry j, lexicographically on (f, g, row, col) as Python compares tuples."""
    if f[i] != f[j]:
        return f[i] < f[j]
    if g[i] != g[j]:
        return g[i] < g[j]
    if r[i] != r[j]:
        return r[i] < r[j]
    return c[i] < c[j]


@_jit
def _swap(f, g, r, c, i, j):  # type: ignore[no-untyped-def]
    f[i], f[j] = f[j], f[i]
    g[i], g[j] = g[j], g[i]
    r[i], r[j] = r[j], r[i]
    c[i], c[j] = c[j], c[i]


@_jit
def _nb_astar(occ, sr, sc, gr, gc, dr_, dc_):  # type: ignore[no-untyped-def]
    """Cells ``(K, 2)`` of the A* path, or an empty array when the goal is unreachable."""
    rows, cols = occ.shape
    sqrt2 = np.sqrt(2.0)
    g = np.full((rows, cols), np.inf)
    parent = np.full((rows, cols, 2), -1, dtype=np.int64)
    closed = np.zeros((rows, cols), dtype=np.bool_)
    cap = 8 * rows * cols + 1  # every closed cell pushes each neighbour at most once
    hf = np.empty(cap)
    hg = np.empty(cap)
    hr = np.empty(cap, dtype=np.int64)
    hc = np.empty(cap, dtype=np.int64)
    n = 0
    g[sr, sc] = 0.0
    hf[0] = np.sqrt(float((sr - gr) * (sr - gr) + (sc - gc) * (sc - gc)))
    hg[0] = 0.0
    hr[0] = sr
    hc[0] = sc
    n = 1
    while n > 0:
        g_cur, r, c = hg[0], hr[0], hc[0]
        n -= 1
        if n > 0:  # pop: move the last entry to the root and sift it down
            hf[0], hg[0], hr[0], hc[0] = hf[n], hg[n], hr[n], hc[n]
            i = 0
            while True:
                left = 2 * i + 1
                if left >= n:
                    break
                best = left
                if left + 1 < n and _less(hf, hg, hr, hc, left + 1, left):
                    best = left + 1
                if _less(hf, hg, hr, hc, best, i):
                    _swap(hf, hg, hr, hc, best, i)
                    i = best
                else:
                    break
        if closed[r, c]:
            continue
        closed[r, c] = True
        if r == gr and c == gc:
            length = 1
            pr, pc = r, c
            while pr != sr or pc != sc:
                pr, pc = parent[pr, pc, 0], parent[pr, pc, 1]
                length += 1
            out = np.empty((length, 2), dtype=np.int64)
            pr, pc = r, c
            for k in range(length - 1, -1, -1):
                out[k, 0] = pr
                out[k, 1] = pc
                if k > 0:
                    pr, pc = parent[pr, pc, 0], parent[pr, pc, 1]
            return out
        for k in range(8):
            dr, dc = dr_[k], dc_[k]
            nr, nc = r + dr, c + dc
            if nr < 0 or nr >= rows or nc < 0 or nc >= cols or occ[nr, nc] or closed[nr, nc]:
                continue
            if dr != 0 and dc != 0 and (occ[r + dr, c] or occ[r, c + dc]):
                continue
            g_new = g_cur + (sqrt2 if k >= 4 else 1.0)
            if g_new < g[nr, nc]:
                g[nr, nc] = g_new
                parent[nr, nc, 0] = r
                parent[nr, nc, 1] = c
                # push and sift up
                j = n
                hf[j] = g_new + np.sqrt(float((nr - gr) * (nr - gr) + (nc - gc) * (nc - gc)))
                hg[j] = g_new
                hr[j] = nr
                hc[j] = nc
                n += 1
                while j > 0:
                    p = (j - 1) // 2
                    if _less(hf, hg, hr, hc, j, p):
                        _swap(hf, hg, hr, hc, j, p)
                        j = p
                    else:
                        break
    return np.empty((0, 2), dtype=np.int64)


@_jit
def _nb_line_of_sight(occ, r0, c0, r1, c1):  # type: ignore[no-untyped-def]
    """``planning.line_of_sight`` for in-bounds cells: no touched cell is occupied.

    The reference sorts the parameters ``t`` where the segment crosses the grid lines between rows
    (``t = (2k + 1 - 2 r0) / (2 dr)``) and columns, drops duplicates, and tests the cell at every
    midpoint between consecutive distinct ``t`` (plus 0 and 1). Both sequences are monotonic in ``k``,
    so here they are merged in order without an array; the arithmetic per ``t`` is the same.
    """
    dr, dc = r1 - r0, c1 - c0
    nrow, ncol = abs(dr), abs(dc)  # grid lines crossed
    # k-th crossing in increasing t: row line k0 + sk * i
    kr0 = r0 if dr > 0 else r0 - 1
    kc0 = c0 if dc > 0 else c0 - 1
    sr = 1 if dr > 0 else -1
    sc = 1 if dc > 0 else -1
    i = 0
    j = 0
    prev = 0.0
    while True:
        tr = float(2 * (kr0 + sr * i) + 1 - 2 * r0) / float(2 * dr) if i < nrow else 2.0
        tc = float(2 * (kc0 + sc * j) + 1 - 2 * c0) / float(2 * dc) if j < ncol else 2.0
        t = min(tr, tc)
        if t > 1.0:
            t = 1.0
        if t != prev:
            mid = 0.5 * (prev + t)
            if occ[int(np.rint(r0 + mid * dr)), int(np.rint(c0 + mid * dc))]:
                return False
            prev = t
        if t >= 1.0:
            break
        if tr == t:
            i += 1
        if tc == t:
            j += 1
    if dr != 0 and dc != 0:
        for k in range(min(r0, r1), max(r0, r1)):
            num = dc * (2 * k + 1 - 2 * r0)
            if num % dr != 0:
                continue
            twice_col = 2 * c0 + num // dr
            if twice_col % 2 != 1:
                continue
            vc = (twice_col - 1) // 2
            if occ[k, vc] or occ[k + 1, vc] or occ[k, vc + 1] or occ[k + 1, vc + 1]:
                return False
    return True


@_jit
def _nb_simplify(occ, cells):  # type: ignore[no-untyped-def]
    """Indices into ``cells`` kept by ``planning.simplify_path``."""
    n = cells.shape[0]
    keep = np.empty(n, dtype=np.int64)
    keep[0] = 0
    m = 1
    i = 0
    while i < n - 1:
        j = n - 1
        while j > i + 1 and not _nb_line_of_sight(occ, cells[i, 0], cells[i, 1], cells[j, 0], cells[j, 1]):
            j -= 1
        keep[m] = j
        m += 1
        i = j
    return keep[:m]


def astar(occupancy: np.ndarray, start: Cell, goal: Cell) -> list[Cell] | None:
    """Exactly :func:`falter_gym.planning.astar` (same cells), compiled."""
    if not HAVE_NUMBA:  # pragma: no cover
        return _astar_reference(occupancy, start, goal)
    occ = np.ascontiguousarray(occupancy, dtype=bool)
    rows, cols = occ.shape
    sr, sc, gr, gc = int(start[0]), int(start[1]), int(goal[0]), int(goal[1])
    for r, c in ((sr, sc), (gr, gc)):
        if not (0 <= r < rows and 0 <= c < cols) or occ[r, c]:
            return None
    cells = _nb_astar(occ, sr, sc, gr, gc, _DR, _DC)
    if len(cells) == 0:
        return None
    return [(int(r), int(c)) for r, c in cells]


def simplify_path(occupancy: np.ndarray, path: list[Cell]) -> list[Cell]:
    """Exactly :func:`falter_gym.planning.simplify_path` for on-grid paths, compiled."""
    if not HAVE_NUMBA or len(path) <= 2:
        return _simplify_reference(occupancy, path)
    occ = np.ascontiguousarray(occupancy, dtype=bool)
    cells = np.asarray(path, dtype=np.int64).reshape(-1, 2)
    rows, cols = occ.shape
    if cells[:, 0].min() < 0 or cells[:, 0].max() >= rows or cells[:, 1].min() < 0 or cells[:, 1].max() >= cols:
        return _simplify_reference(occupancy, path)  # off-grid cells: the reference's rules
    return [path[int(k)] for k in _nb_simplify(occ, cells)]
