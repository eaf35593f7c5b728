"""Situational 3D path planner: A* over copter-sized image nodes on depth layers (thesis ch. 6.2).

The image is tiled with copter-sized node rectangles (150x50 px at 640x480 in the thesis), one node
centred on the image centre (the thesis's node frame, fig. 6.5, has its origin there). The tiling is
repeated on depth layers from 0.9 m to 3.0 m. Node ``(ix, iy, k)`` stands for the copter at the 3D
camera-frame point :func:`~falter_gym.planning.geometry.pixel_to_camera` of its centre pixel at layer
depth ``d_k`` (fig. 6.6).

Occupancy (derived from the metric depth image): node ``(ix, iy, k)`` is blocked when any pixel of its
rectangle has an obstacle at depth ``<= d_k + margin_m``. Saturated pixels (``>= far_m``, nothing seen
within range) never block, so at the last layer a node is free exactly when its rectangle is all zero
in the binary depth image, the criterion of the spiral scan. Freedom is monotone in depth: a node free
at layer ``k`` is free at every nearer layer, so a free node means the whole viewing tube up to it is
clear.

Moves: the 8 neighbours within a layer and the 8 + 1 neighbours on the next (farther) layer; a move
that is diagonal in the image may not cut a corner (both image-orthogonal neighbours on the destination
layer must be free, as in :func:`falter_gym.planning.grid.astar`). Costs, eq. 6.1-6.3, in metres on the
nodes' 3D points: ``G_new = G_curr + |p_new - p_curr|``, ``H = |p_goal - p|``, ``F = G + H``. (The printed
eq. 6.1 has ``dest`` in place of the new node, a typo: it would make G equal to H.) H is the straight-line
distance, so it is consistent and the path found is the shortest on this node graph.
"""

from __future__ import annotations

import heapq
import itertools
import math
from collections.abc import Callable, Hashable, Iterable
from dataclasses import dataclass
from typing import TypeVar

import numpy as np

from falter_gym.jit import HAVE_NUMBA
from falter_gym.jit import jit as _jit
from falter_gym.planning.depth import FAR_EPS_M, FAR_M, NEAR_M
from falter_gym.planning.geometry import KINECT_HFOV_DEG, KINECT_VFOV_DEG, pixel_to_camera

NodeT = TypeVar("NodeT", bound=Hashable)
Node3 = tuple[int, int, int]
"""Node index ``(ix, iy, k)``: node column, node row, depth layer."""

DEFAULT_LAYER_SPACING_M = 0.3
"""Default spacing of the depth layers [m]: 0.9, 1.2, ..., 3.0 (8 layers)."""
DEFAULT_MARGIN_M = 0.25
"""Default depth clearance in front of a node [m] (about the copter's half depth)."""


def astar_graph(
    start: NodeT,
    goal: NodeT,
    neighbours: Callable[[NodeT], Iterable[tuple[NodeT, float]]],
    heuristic: Callable[[NodeT], float],
) -> list[NodeT] | None:
    """Generic A* (eq. 6.1-6.3) on an implicit graph with hashable nodes.

    Args:
        start: start node (assumed valid).
        goal: goal node.
        neighbours: ``node -> iterable of (neighbour, step cost >= 0)``.
        heuristic: ``node -> estimated remaining cost to goal``; admissible and consistent for an
            optimal result.

    Returns:
        Nodes from ``start`` to ``goal`` inclusive, or ``None`` when the goal is unreachable.
    """
    tie = itertools.count()
    g_cost: dict[NodeT, float] = {start: 0.0}
    parent: dict[NodeT, NodeT] = {}
    closed: set[NodeT] = set()
    open_heap: list[tuple[float, int, float, NodeT]] = [(heuristic(start), next(tie), 0.0, start)]
    while open_heap:
        _, _, g_cur, node = heapq.heappop(open_heap)
        if node in closed:
            continue
        closed.add(node)
        if node == goal:
            path = [node]
            while path[-1] != start:
                path.append(parent[path[-1]])
            return path[::-1]
        for nxt, step in neighbours(node):
            if nxt in closed:
                continue
            g_new = g_cur + step
            if g_new < g_cost.get(nxt, math.inf):
                g_cost[nxt] = g_new
                parent[nxt] = node
                heapq.heappush(open_heap, (g_new + heuristic(nxt), next(tie), g_new, nxt))
    return None


def layer_depths(
    near_m: float = NEAR_M, far_m: float = FAR_M, spacing_m: float = DEFAULT_LAYER_SPACING_M
) -> np.ndarray:
    """Equally spaced depth layers from ``near_m`` to ``far_m`` inclusive [m].

    The spacing is adjusted to the nearest value that divides ``far_m - near_m``; at least 2 layers.
    """
    if far_m <= near_m or spacing_m <= 0:
        raise ValueError(f"need far_m > near_m and spacing_m > 0, got {near_m}, {far_m}, {spacing_m}")
    n = max(1, round((far_m - near_m) / spacing_m))
    return np.linspace(near_m, far_m, n + 1)


@dataclass(frozen=True)
class NodeGrid:
    """Copter-sized node rectangles tiling the image, one of them centred.

    Attributes:
        x0: ``(nx,)`` left column of each node column's rectangles [px].
        y0: ``(ny,)`` top row of each node row's rectangles [px].
        rect_wh: node rectangle ``(w, h)`` [px].
        centre: ``(ix, iy)`` index of the centred node (the start, fig. 6.1).
        image_wh: image ``(W, H)`` [px].
    """

    x0: np.ndarray
    y0: np.ndarray
    rect_wh: tuple[int, int]
    centre: tuple[int, int]
    image_wh: tuple[int, int]

    @property
    def u(self) -> np.ndarray:
        """``(nx,)`` centre column of each node column [px] (fractional for even widths)."""
        return self.x0 + (self.rect_wh[0] - 1) / 2.0

    @property
    def v(self) -> np.ndarray:
        """``(ny,)`` centre row of each node row [px]."""
        return self.y0 + (self.rect_wh[1] - 1) / 2.0


def _axis_starts(size: int, extent: int, stride: int) -> tuple[np.ndarray, int]:
    """Rectangle starts along one axis, all fully inside ``[0, size)``, and the centred one's index."""
    centre = (size - extent) // 2
    before = centre // stride
    after = (size - extent - centre) // stride
    return centre + stride * np.arange(-before, after + 1), before


def node_grid(
    image_wh: tuple[int, int], rect_wh: tuple[int, int], stride_wh: tuple[int, int] | None = None
) -> NodeGrid:
    """Tile a ``(W, H)`` image with ``rect_wh`` node rectangles [px], one centred, all fully inside.

    Args:
        image_wh: image ``(W, H)`` [px].
        rect_wh: node (copter) rectangle ``(w, h)`` [px], at most the image size.
        stride_wh: distance between neighbouring node centres [px]; default ``rect_wh``
            (non-overlapping nodes as in the thesis), smaller gives a finer, overlapping grid.
    """
    (img_w, img_h), (w, h) = image_wh, rect_wh
    sx, sy = stride_wh if stride_wh is not None else rect_wh
    if not (0 < w <= img_w and 0 < h <= img_h) or sx < 1 or sy < 1:
        raise ValueError(f"invalid node rectangle {rect_wh} / stride {stride_wh} for image {image_wh}")
    x0, cx = _axis_starts(img_w, w, sx)
    y0, cy = _axis_starts(img_h, h, sy)
    return NodeGrid(x0=x0, y0=y0, rect_wh=(int(w), int(h)), centre=(cx, cy), image_wh=(int(img_w), int(img_h)))


def _grid_depth(depth_m: np.ndarray, grid: NodeGrid) -> np.ndarray:
    """``depth_m`` [m] as float32, checked to be the ``grid``'s image."""
    d = np.asarray(depth_m, dtype=np.float32)
    if d.shape != (grid.image_wh[1], grid.image_wh[0]):
        raise ValueError(f"depth image shape {d.shape} does not match grid image {grid.image_wh}")
    return d


@_jit
def _nb_node_min_depth(d, y0, x0, w, h, near, threshold, out):  # type: ignore[no-untyped-def]
    inf = np.float32(np.inf)
    for i in range(y0.shape[0]):
        for j in range(x0.shape[0]):
            m = inf
            for y in range(y0[i], y0[i] + h):
                for x in range(x0[j], x0[j] + w):
                    v = d[y, x]
                    if v != v:  # NaN
                        v = near
                    if v >= threshold:
                        v = inf
                    m = min(m, v)
            out[i, j] = m


def node_min_depth(depth_m: np.ndarray, grid: NodeGrid, far_m: float = FAR_M, near_m: float = NEAR_M) -> np.ndarray:
    """Nearest obstacle depth inside each node rectangle [m], ``(ny, nx)``.

    Saturated pixels (``>= far_m - eps``, nothing within range) count as ``inf``; NaN counts as
    ``near_m`` (unknown = obstacle). One compiled pass over the nodes' pixels, in float32 as
    :func:`node_min_depth_reference` (the same minima).
    """
    d = _grid_depth(depth_m, grid)
    if not HAVE_NUMBA:  # pragma: no cover - numba is a dependency
        return node_min_depth_reference(d, grid, far_m, near_m)
    out = np.empty((len(grid.y0), len(grid.x0)))
    w, h = grid.rect_wh
    # (the reference compares float32 pixels with the threshold as float32: numpy's weak Python scalars)
    threshold = np.float32(far_m - FAR_EPS_M)
    y0, x0 = np.asarray(grid.y0, np.int64), np.asarray(grid.x0, np.int64)
    _nb_node_min_depth(np.ascontiguousarray(d), y0, x0, int(w), int(h), np.float32(near_m), threshold, out)
    return out


def node_min_depth_reference(
    depth_m: np.ndarray, grid: NodeGrid, far_m: float = FAR_M, near_m: float = NEAR_M
) -> np.ndarray:
    """:func:`node_min_depth` in numpy: the pixels mapped, then column minima per node row, then per node."""
    d = _grid_depth(depth_m, grid)
    d = np.where(np.isnan(d), np.float32(near_m), d)
    d = np.where(d >= far_m - FAR_EPS_M, np.float32(np.inf), d)
    w, h = grid.rect_wh
    out = np.empty((len(grid.y0), len(grid.x0)))
    for i, y in enumerate(grid.y0):  # per row of nodes: the column minima of its rows, then per node
        cols = d[y : y + h].min(axis=0)
        for j, x in enumerate(grid.x0):
            out[i, j] = cols[x : x + w].min()
    return out


def free_nodes(min_depth: np.ndarray, depths: np.ndarray, margin_m: float = DEFAULT_MARGIN_M) -> np.ndarray:
    """``(n_layers, ny, nx)`` bool: node free at layer ``k`` iff its nearest obstacle > ``d_k + margin_m``."""
    return np.asarray(min_depth)[None, :, :] > (np.asarray(depths, dtype=float)[:, None, None] + margin_m)


def node_points(
    grid: NodeGrid, depths: np.ndarray, hfov_deg: float = KINECT_HFOV_DEG, vfov_deg: float = KINECT_VFOV_DEG
) -> np.ndarray:
    """``(n_layers, ny, nx, 3)`` camera-frame 3D points of all node centres [m]."""
    uu, vv = np.meshgrid(grid.u, grid.v)
    d = np.asarray(depths, dtype=float)[:, None, None]
    w, h = grid.image_wh
    return pixel_to_camera(uu[None], vv[None], d, w, h, hfov_deg, vfov_deg)


def _goal_index(grid: NodeGrid, target_px: tuple[float, float]) -> tuple[int, int]:
    """Node whose centre is nearest to the target pixel (the node containing it), clipped to the grid."""
    sx = grid.x0[1] - grid.x0[0] if len(grid.x0) > 1 else 1
    sy = grid.y0[1] - grid.y0[0] if len(grid.y0) > 1 else 1
    ix = grid.centre[0] + round((target_px[0] - grid.u[grid.centre[0]]) / sx)
    iy = grid.centre[1] + round((target_px[1] - grid.v[grid.centre[1]]) / sy)
    return int(np.clip(ix, 0, len(grid.x0) - 1)), int(np.clip(iy, 0, len(grid.y0) - 1))


def _snap_goal(free_last: np.ndarray, grid: NodeGrid, target_px: tuple[float, float]) -> tuple[int, int] | None:
    """Free last-layer node nearest to the target pixel [px], or ``None`` if none is free."""
    iy, ix = np.nonzero(free_last)
    if ix.size == 0:
        return None
    dist2 = (grid.u[ix] - target_px[0]) ** 2 + (grid.v[iy] - target_px[1]) ** 2
    best = int(np.argmin(dist2))
    return int(ix[best]), int(iy[best])


def _neighbours(free: np.ndarray, points: np.ndarray) -> Callable[[Node3], Iterable[tuple[Node3, float]]]:
    """Neighbour function of the layered node graph: 8 in-layer + 9 next-layer moves, no corner cutting."""
    n_layers, ny, nx = free.shape
    pts = points.tolist()  # nested lists: math.dist on them is much faster than numpy per edge
    is_free = free.tolist()

    def neighbours(node: Node3) -> Iterable[tuple[Node3, float]]:
        ix, iy, k = node
        out: list[tuple[Node3, float]] = []
        for kk in (k, k + 1):
            if kk >= n_layers:
                break
            for dy in (-1, 0, 1):
                for dx in (-1, 0, 1):
                    if kk == k and dx == 0 and dy == 0:
                        continue
                    jx, jy = ix + dx, iy + dy
                    if not (0 <= jx < nx and 0 <= jy < ny) or not is_free[kk][jy][jx]:
                        continue
                    if dx and dy and not (is_free[kk][iy][jx] and is_free[kk][jy][ix]):
                        continue
                    out.append(((jx, jy, kk), math.dist(pts[kk][jy][jx], pts[k][iy][ix])))
        return out

    return neighbours


def plan_path_3d(
    depth_m: np.ndarray,
    target_px: tuple[float, float],
    rect_wh: tuple[int, int],
    *,
    layer_spacing_m: float = DEFAULT_LAYER_SPACING_M,
    near_m: float = NEAR_M,
    far_m: float = FAR_M,
    margin_m: float = DEFAULT_MARGIN_M,
    stride_wh: tuple[int, int] | None = None,
    snap_goal: bool = True,
    hfov_deg: float = KINECT_HFOV_DEG,
    vfov_deg: float = KINECT_VFOV_DEG,
) -> np.ndarray | None:
    """Plan the situational 3D path of ch. 6.2 from the centre node at ``near_m`` to the target at ``far_m``.

    Args:
        depth_m: ``(H, W)`` metric depth image [m], clamped to ``[near_m, far_m]`` (saturated = free).
        target_px: ``(x, y)`` = (column, row) target pixel [px], e.g. the (filtered) safe-area centre.
        rect_wh: node (copter) rectangle ``(w, h)`` [px].
        layer_spacing_m: spacing of the depth layers [m] (see :func:`layer_depths`).
        near_m: first layer, where the start node lies [m].
        far_m: last layer, where the goal node lies [m].
        margin_m: depth clearance [m]: a node at layer ``d`` is blocked by obstacles at ``<= d + margin_m``.
        stride_wh: node centre spacing [px], default ``rect_wh`` (see :func:`node_grid`).
        snap_goal: if the goal node (the node containing the target pixel; the nearest node when the
            target lies in the border strip no node covers) is blocked, use the free last-layer node
            nearest to the target instead of giving up.
        hfov_deg: horizontal field of view [deg].
        vfov_deg: vertical field of view [deg].

    Returns:
        ``(N, 3)`` camera-frame path points [m] (x forward, y left, z up) from the start node to the
        goal node, or ``None`` when the start is blocked, no goal is free or the goal is unreachable.
    """
    d = np.asarray(depth_m, dtype=float)
    grid = node_grid((d.shape[1], d.shape[0]), rect_wh, stride_wh)
    depths = layer_depths(near_m, far_m, layer_spacing_m)
    free = free_nodes(node_min_depth(d, grid, far_m, near_m), depths, margin_m)
    points = node_points(grid, depths, hfov_deg, vfov_deg)
    start: Node3 = (grid.centre[0], grid.centre[1], 0)
    gx, gy = _goal_index(grid, target_px)
    last = len(depths) - 1
    if not free[last, gy, gx]:
        snapped = _snap_goal(free[last], grid, target_px) if snap_goal else None
        if snapped is None:
            return None
        gx, gy = snapped
    if not free[start[2], start[1], start[0]]:
        return None
    goal: Node3 = (gx, gy, last)
    goal_point = points[last, gy, gx].tolist()
    pts = points.tolist()

    def heuristic(node: Node3) -> float:
        return math.dist(goal_point, pts[node[2]][node[1]][node[0]])

    nodes = astar_graph(start, goal, _neighbours(free, points), heuristic)
    if nodes is None:
        return None
    return np.array([points[k, iy, ix] for ix, iy, k in nodes])
