"""A* across height layers: a 2D grid per height band, joined by height changes in place.

A path may fly in one layer, change height where the copter may do so (``transit``), and fly on in
another: "under the hanging box, forward, climb, over the low one" is one search, where a planner that
picks one band and plans flat in it finds no path at all.
"""

from __future__ import annotations

import heapq
import math

import numpy as np

from falter_gym.planning.grid import _NEIGHBOURS

Node = tuple[int, int, int]
"""``(layer, row, col)`` [index, cells, cells]."""


def layered_astar(
    blocked: np.ndarray,
    transit: np.ndarray,
    start: Node,
    goal: tuple[int, int],
    climb_cost: np.ndarray,
) -> list[Node] | None:
    """Shortest path over ``L`` stacked 2D grids (layers ordered by height) with A*.

    Within a layer: 8-connected moves of cost 1 and sqrt(2) [cells], no corner cutting, as
    :func:`falter_gym.planning.astar`. Between layers ``l`` and ``l + 1`` at one cell (a height change in
    place): allowed where both layers' cells are free and in ``transit``, at cost ``climb_cost[l]``
    [cells]. The goal is the cell ``goal`` in any layer; the heuristic is the Euclidean distance to it
    in the plane (admissible: height changes cost >= 0).

    Args:
        blocked: ``(L, rows, cols)`` bool, True = occupied.
        transit: ``(L, rows, cols)`` bool, True = the copter may change height into or out of this
            layer at this cell.
        start: ``(layer, row, col)``.
        goal: ``(row, col)``.
        climb_cost: ``(L - 1,)`` cost [cells] of a change between layers ``l`` and ``l + 1`` (>= 0).

    Returns:
        The nodes from ``start`` to the goal inclusive, or ``None`` if no layer's goal cell is
        reachable or the start is occupied or off the grid. Ties break as the heap order of
        ``(f, g, layer, row, col)``.
    """
    occ = np.asarray(blocked, dtype=bool)
    tr = np.asarray(transit, dtype=bool)
    cost = np.asarray(climb_cost, dtype=float)
    if occ.ndim != 3 or tr.shape != occ.shape:
        raise ValueError(f"blocked and transit must be (L, rows, cols) alike, got {occ.shape} and {tr.shape}")
    if cost.shape != (occ.shape[0] - 1,) or (cost < 0).any():
        raise ValueError(f"climb_cost must be {occ.shape[0] - 1} values >= 0, got {cost.tolist()}")
    layers, rows, cols = occ.shape
    s = (int(start[0]), int(start[1]), int(start[2]))
    gr, gc = int(goal[0]), int(goal[1])
    if not (0 <= s[0] < layers and 0 <= s[1] < rows and 0 <= s[2] < cols) or occ[s]:
        return None
    if not (0 <= gr < rows and 0 <= gc < cols):
        return None
    g = np.full(occ.shape, np.inf)
    parent: dict[Node, Node] = {}
    closed = np.zeros(occ.shape, dtype=bool)
    g[s] = 0.0
    heap: list[tuple[float, float, int, int, int]] = [(math.hypot(s[1] - gr, s[2] - gc), 0.0, *s)]
    while heap:
        _, g_cur, lay, r, c = heapq.heappop(heap)
        if closed[lay, r, c]:
            continue
        closed[lay, r, c] = True
        if (r, c) == (gr, gc):
            path = [(lay, r, c)]
            while path[-1] != s:
                path.append(parent[path[-1]])
            return path[::-1]
        moves = [(lay, r + dr, c + dc, step, dr, dc) for dr, dc, step in _NEIGHBOURS]
        if tr[lay, r, c]:
            moves += [(lay + d, r, c, float(cost[min(lay, lay + d)]), 0, 0) for d in (-1, 1) if 0 <= lay + d < layers]
        for nl, nr, nc, step, dr, dc in moves:
            if not (0 <= nr < rows and 0 <= nc < cols) or occ[nl, nr, nc] or closed[nl, nr, nc]:
                continue
            if nl != lay and not tr[nl, nr, nc]:
                continue
            if dr and dc and (occ[lay, r + dr, c] or occ[lay, r, c + dc]):
                continue
            g_new = g_cur + step
            if g_new < g[nl, nr, nc]:
                g[nl, nr, nc] = g_new
                parent[(nl, nr, nc)] = (lay, r, c)
                heapq.heappush(heap, (g_new + math.hypot(nr - gr, nc - gc), g_new, nl, nr, nc))
    return None


def layered_cost(path: list[Node], climb_cost: np.ndarray) -> float:
    """The cost [cells] of a :func:`layered_astar` path: planar steps plus its height changes."""
    total = 0.0
    for (l0, r0, c0), (l1, r1, c1) in zip(path[:-1], path[1:]):
        total += float(climb_cost[min(l0, l1)]) if l0 != l1 else math.hypot(r1 - r0, c1 - c0)
    return total
