"""Compiled 2D grid search for world generation: the same results as :func:`falter_gym.planning.astar`
and :func:`falter_gym.planning.simplify_path`, 30-300x faster.

``planning`` keeps the readable pure-Python reference versions (numpy/opencv only, DESIGN.md); the env
calls these on every ``reset()`` (feasibility A*, route A*, string pulling on a 0.1 m grid), where the
Python versions cost ~30 ms. They are line-by-line ports and return *identical* cells (tested against the
references in ``tests/test_env_speedups.py``), so a seed gives the same world as before:

* A*: same neighbour order, same costs (``1`` and ``sqrt(2)`` per move, heuristic
  ``sqrt(dr^2 + dc^2)``, which equals Python's ``math.hypot`` for integer offsets), same no-corner-cutting
  rule. Heap entries ``(f, g, row, col)`` are all distinct (a cell is re-pushed only with a strictly
  smaller ``g``), so the pop order is the lexicographic order whatever heap implementation is used.
* Line of sight: the same grid-line crossing parameters, midpoints, rounding and vertex rule as
  ``planning.grid._touched_cells``, evaluated with the same floating-point operations.

Without numba the functions fall back to the ``planning`` references.
"""

from __future__ import annotations

import cv2
import numpy as np

from falter_gym.jit import HAVE_NUMBA
from falter_gym.jit import jit as _jit
from falter_gym.planning import astar as _astar_reference
from falter_gym.planning import layered_astar as _layered_reference
from falter_gym.planning import line_of_sight as _los_reference
from falter_gym.planning import simplify_path as _simplify_reference

Cell = tuple[int, int]

_DR = np.array([-1, 1, 0, 0, -1, -1, 1, 1], dtype=np.int64)
_DC = np.array([0, 0, -1, 1, -1, 1, -1, 1], dtype=np.int64)


@_jit
def _less(f, g, key, i, j):  # type: ignore[no-untyped-def]
    """Heap entry i < entry j, lexicographically on (f, g, row, col) as Python compares the reference's
    tuples; a flat cell index ``key = row * width + col`` orders (row, col) pairs the same way."""
    if f[i] != f[j]:
        return f[i] < f[j]
    if g[i] != g[j]:
        return g[i] < g[j]
    return key[i] < key[j]


@_jit
def _swap(f, g, key, i, j):  # type: ignore[no-untyped-def]
    f[i], f[j] = f[j], f[i]
    g[i], g[j] = g[j], g[i]
    key[i], key[j] = key[j], key[i]


@_jit
def _sift_down(hf, hg, hkey, n):  # type: ignore[no-untyped-def]
    """Pop the heap's root: move entry ``n`` (the last, ``n`` entries remaining) to the root and sift it down."""
    if n > 0:
        hf[0], hg[0], hkey[0] = hf[n], hg[n], hkey[n]
        i = 0
        while True:
            left = 2 * i + 1
            if left >= n:
                break
            best = left
            if left + 1 < n and _less(hf, hg, hkey, left + 1, left):
                best = left + 1
            if _less(hf, hg, hkey, best, i):
                _swap(hf, hg, hkey, best, i)
                i = best
            else:
                break


@_jit
def _push(hf, hg, hkey, j, f, g, key):  # type: ignore[no-untyped-def]
    """Push entry ``(f, g, key)`` as the heap's ``j``-th (its new last) and sift it up to its place."""
    hf[j], hg[j], hkey[j] = f, g, key
    while j > 0:
        p = (j - 1) // 2
        if _less(hf, hg, hkey, j, p):
            _swap(hf, hg, hkey, j, p)
            j = p
        else:
            break


@_jit
def _start_search(g, parent, closed, hf, hg, hkey, start, h):  # type: ignore[no-untyped-def]
    """Reset the work buffers and put ``start`` (heuristic ``h``) on the heap as its only entry."""
    g[:] = np.inf
    parent[:] = -1
    closed[:] = False
    g[start] = 0.0
    hf[0], hg[0], hkey[0] = h, 0.0, start


@_jit
def _trace_back(parent, start, cur):  # type: ignore[no-untyped-def]
    """The flat cells from ``start`` to ``cur`` along ``parent``."""
    length = 1
    k = cur
    while k != start:
        k = parent[k]
        length += 1
    out = np.empty(length, dtype=np.int64)
    k = cur
    for m in range(length - 1, -1, -1):
        out[m] = k
        k = parent[k]
    return out


@_jit
def _nb_astar(blocked, width, start, goal, steps, vert, horiz, g, parent, closed, hf, hg, hkey):  # type: ignore[no-untyped-def]
    """A* on the grid padded by one blocked cell on every side (so that no neighbour needs a bounds
    check: an off-grid neighbour is a blocked one, as the reference treats it). Cells are flat indices
    into the padded grid of ``width`` columns; ``steps`` are the eight neighbour offsets in the
    reference's order, orthogonal first, ``vert`` / ``horiz`` the offsets of the two cells a diagonal
    move may not cut (``dr * width`` and ``dc``). Returns the flat cells of the path, or an empty array.

    ``key = row * width + col`` orders cells as the reference's ``(row, col)`` tuples do, so heap
    entries compare like its ``(f, g, row, col)``. ``g``, ``parent``, ``closed`` and the heap arrays
    (``8 * cells + 1`` entries) are work buffers the caller keeps between calls.
    """
    sqrt2 = np.sqrt(2.0)
    sr, sc = start // width, start % width
    gr, gc = goal // width, goal % width
    _start_search(g, parent, closed, hf, hg, hkey, start, np.sqrt(float((sr - gr) * (sr - gr) + (sc - gc) * (sc - gc))))
    n = 1
    while n > 0:
        g_cur, cur = hg[0], hkey[0]
        n -= 1
        _sift_down(hf, hg, hkey, n)
        if closed[cur]:
            continue
        closed[cur] = True
        if cur == goal:
            return _trace_back(parent, start, cur)
        for k in range(8):
            nxt = cur + steps[k]
            if blocked[nxt] or closed[nxt]:
                continue
            if k >= 4 and (blocked[cur + vert[k]] or blocked[cur + horiz[k]]):
                continue
            g_new = g_cur + (sqrt2 if k >= 4 else 1.0)
            if g_new < g[nxt]:
                g[nxt] = g_new
                parent[nxt] = cur
                nr, nc = nxt // width, nxt % width
                _push(
                    hf, hg, hkey, n, g_new + np.sqrt(float((nr - gr) * (nr - gr) + (nc - gc) * (nc - gc))), g_new, nxt
                )
                n += 1
    return np.empty(0, dtype=np.int64)


@_jit
def _nb_layered_astar(
    blocked, transit, plane, width, start, goal, steps, vert, horiz, climb, g, parent, closed, hf, hg, hkey
):  # type: ignore[no-untyped-def]
    """:func:`_nb_astar` over layers of ``plane`` padded cells each (flat index ``layer * plane + cell``),
    plus the moves between neighbouring layers at one cell where ``transit`` holds at both ends, of cost
    ``climb[layer]``; ``goal`` is a cell index within a plane (reached in any layer). The flat index orders
    nodes as the reference's ``(layer, row, col)`` tuples."""
    sqrt2 = np.sqrt(2.0)
    layers = blocked.shape[0] // plane
    sp = start % plane
    sr, sc = sp // width, sp % width
    gr, gc = goal // width, goal % width
    _start_search(g, parent, closed, hf, hg, hkey, start, np.sqrt(float((sr - gr) * (sr - gr) + (sc - gc) * (sc - gc))))
    n = 1
    while n > 0:
        g_cur, cur = hg[0], hkey[0]
        n -= 1
        _sift_down(hf, hg, hkey, n)
        if closed[cur]:
            continue
        closed[cur] = True
        if cur % plane == goal:
            return _trace_back(parent, start, cur)
        lay = cur // plane
        for k in range(10):
            if k < 8:
                nxt = cur + steps[k]
                step = sqrt2 if k >= 4 else 1.0
            else:
                d = -1 if k == 8 else 1
                if not transit[cur] or lay + d < 0 or lay + d >= layers:
                    continue
                nxt = cur + d * plane
                if not transit[nxt]:
                    continue
                step = climb[min(lay, lay + d)]
            if blocked[nxt] or closed[nxt]:
                continue
            if 4 <= k < 8 and (blocked[cur + vert[k]] or blocked[cur + horiz[k]]):
                continue
            g_new = g_cur + step
            if g_new < g[nxt]:
                g[nxt] = g_new
                parent[nxt] = cur
                np_ = nxt % plane
                nr, nc = np_ // width, np_ % width
                _push(
                    hf, hg, hkey, n, g_new + np.sqrt(float((nr - gr) * (nr - gr) + (nc - gc) * (nc - gc))), g_new, nxt
                )
                n += 1
    return np.empty(0, dtype=np.int64)


_WORK: dict[int, tuple[np.ndarray, ...]] = {}


def _work_buffers(cells: int, moves: int = 8) -> tuple[np.ndarray, ...]:
    """Per-grid-size work buffers of :func:`_nb_astar` (``moves`` neighbours per node), allocated once per
    process."""
    buf = _WORK.get(cells)
    if buf is None or len(buf[3]) < moves * cells + 1:
        cap = moves * cells + 1
        buf = (
            np.empty(cells),
            np.empty(cells, dtype=np.int64),
            np.empty(cells, dtype=np.bool_),
            np.empty(cap),
            np.empty(cap),
            np.empty(cap, dtype=np.int64),
        )
        if len(_WORK) >= 4:  # keep a few grid sizes: worlds of one env and a planner's windows share them
            _WORK.clear()
        _WORK[cells] = buf
    return buf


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
    occ = np.asarray(occupancy, dtype=bool)
    rows, cols = occ.shape
    sr, sc, gr, gc = int(start[0]), int(start[1]), int(goal[0]), int(goal[1])
    for r, c in ((sr, sc), (gr, gc)):
        if not (0 <= r < rows and 0 <= c < cols) or occ[r, c]:
            return None
    width = cols + 2
    blocked = np.ones((rows + 2, width), dtype=bool)
    blocked[1:-1, 1:-1] = occ
    cells = _nb_astar(
        blocked.reshape(-1),
        width,
        (sr + 1) * width + sc + 1,
        (gr + 1) * width + gc + 1,
        _DR * width + _DC,
        _DR * width,
        _DC,
        *_work_buffers(blocked.size),
    )
    if len(cells) == 0:
        return None
    return list(zip((cells // width - 1).tolist(), (cells % width - 1).tolist()))


def layered_astar(
    blocked: np.ndarray, transit: np.ndarray, start: tuple[int, int, int], goal: Cell, climb_cost: np.ndarray
) -> list[tuple[int, int, int]] | None:
    """Exactly :func:`falter_gym.planning.layered_astar` (same nodes), compiled."""
    if not HAVE_NUMBA:  # pragma: no cover
        return _layered_reference(blocked, transit, start, goal, climb_cost)
    occ = np.asarray(blocked, dtype=bool)
    tr = np.asarray(transit, dtype=bool)
    cost = np.asarray(climb_cost, dtype=float)
    if occ.ndim != 3 or tr.shape != occ.shape or cost.shape != (occ.shape[0] - 1,) or (cost < 0).any():
        return _layered_reference(blocked, transit, start, goal, climb_cost)  # (its errors)
    layers, rows, cols = occ.shape
    sl, sr, sc, gr, gc = (int(v) for v in (*start, *goal))
    if not (0 <= sl < layers and 0 <= sr < rows and 0 <= sc < cols) or occ[sl, sr, sc]:
        return None
    if not (0 <= gr < rows and 0 <= gc < cols):
        return None
    width = cols + 2
    plane = (rows + 2) * width
    padded = np.ones((layers, rows + 2, width), dtype=bool)
    padded[:, 1:-1, 1:-1] = occ
    through = np.zeros((layers, rows + 2, width), dtype=bool)
    through[:, 1:-1, 1:-1] = tr
    nodes = _nb_layered_astar(
        padded.reshape(-1),
        through.reshape(-1),
        plane,
        width,
        sl * plane + (sr + 1) * width + sc + 1,
        (gr + 1) * width + gc + 1,
        _DR * width + _DC,
        _DR * width,
        _DC,
        np.append(cost, 0.0),
        *_work_buffers(padded.size, 10),
    )
    if len(nodes) == 0:
        return None
    cell = nodes % plane
    return list(zip((nodes // plane).tolist(), (cell // width - 1).tolist(), (cell % width - 1).tolist()))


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


def line_of_sight(occupancy: np.ndarray, a: Cell, b: Cell) -> bool:
    """Exactly :func:`falter_gym.planning.line_of_sight`, compiled (off-grid endpoints give ``False``)."""
    occ = np.asarray(occupancy, dtype=bool)
    rows, cols = occ.shape
    for r, c in (a, b):
        if not (0 <= int(r) < rows and 0 <= int(c) < cols):
            return False
    if not HAVE_NUMBA:  # pragma: no cover
        return _los_reference(occ, a, b)
    return bool(_nb_line_of_sight(np.ascontiguousarray(occ), int(a[0]), int(a[1]), int(b[0]), int(b[1])))


def components(occupancy: np.ndarray) -> np.ndarray:
    """Labels ``(rows, cols)`` int32 of the 4-connected regions of free cells (occupied cells: 0).

    :func:`astar` moves diagonally only between two free orthogonal neighbours (no corner cutting), so
    any diagonal move is two orthogonal ones: a path between two free cells exists exactly when they
    carry the same label. A search doomed to fail (it expands the start's whole region first) is ruled
    out by one lookup; one labelling (OpenCV) costs about as much as one such search."""
    free = np.ascontiguousarray(~np.asarray(occupancy, dtype=bool)).view(np.uint8)
    return cv2.connectedComponents(free, connectivity=4, ltype=cv2.CV_32S)[1]
