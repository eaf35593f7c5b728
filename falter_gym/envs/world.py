"""A world: its static primitives, its floor map (walls and doors only, thesis ch. 8), the true 2D
occupancy, start and goal, and the long-term route planned on the floor map.

Grid convention (:class:`FloorMap`): cell ``[row, col]`` covers
``x in [x0 + col*res, x0 + (col+1)*res)`` and ``y in [y0 + row*res, y0 + (row+1)*res)``, i.e. row
index grows with world y (north). To show a map as an image with north up, flip it vertically.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import cv2
import numpy as np

from falter_gym.envs.gridsearch import astar, simplify_path
from falter_gym.envs.primitives import Kind, Primitives
from falter_gym.planning import path_length
from falter_gym.planning.grid import inflate


@dataclass
class FloorMap:
    """A 2D occupancy grid with grid<->world conversions.

    Attributes:
        occupancy: ``(rows, cols)`` bool, True = occupied.
        resolution: cell edge [m].
        origin: world ``(x, y)`` [m] of the lower-left corner of cell ``(0, 0)``.
    """

    occupancy: np.ndarray
    resolution: float
    origin: tuple[float, float] = (0.0, 0.0)

    @property
    def shape(self) -> tuple[int, int]:
        return self.occupancy.shape  # type: ignore[return-value]

    def world_to_grid(self, xy: np.ndarray | tuple[float, float]) -> tuple[int, int]:
        """The ``(row, col)`` cell containing world point ``xy`` [m] (may be off the grid)."""
        x, y = float(xy[0]), float(xy[1])
        return (
            int(math.floor((y - self.origin[1]) / self.resolution)),
            int(math.floor((x - self.origin[0]) / self.resolution)),
        )

    def grid_to_world(self, cell: tuple[int, int]) -> np.ndarray:
        """World ``(x, y)`` [m] of the centre of cell ``(row, col)``."""
        r, c = cell
        return np.array([self.origin[0] + (c + 0.5) * self.resolution, self.origin[1] + (r + 0.5) * self.resolution])

    def cells_to_world(self, cells: list[tuple[int, int]] | np.ndarray) -> np.ndarray:
        """Vectorised :meth:`grid_to_world`: ``(K, 2)`` cells -> ``(K, 2)`` world points [m]."""
        rc = np.asarray(cells, dtype=float).reshape(-1, 2)
        return np.stack(
            [self.origin[0] + (rc[:, 1] + 0.5) * self.resolution, self.origin[1] + (rc[:, 0] + 0.5) * self.resolution],
            axis=1,
        )

    def in_bounds(self, cell: tuple[int, int]) -> bool:
        return 0 <= cell[0] < self.shape[0] and 0 <= cell[1] < self.shape[1]

    def is_free(self, xy: np.ndarray | tuple[float, float]) -> bool:
        cell = self.world_to_grid(xy)
        return self.in_bounds(cell) and not bool(self.occupancy[cell])

    def inflated(self, radius_m: float) -> FloorMap:
        """A copy with obstacles grown by ``radius_m`` [m] (as :func:`falter_gym.planning.inflate`)."""
        return FloorMap(dilate(self.occupancy, radius_m / self.resolution), self.resolution, self.origin)

    def shortest_path(self, start_xy: np.ndarray, goal_xy: np.ndarray) -> np.ndarray | None:
        """2D A* between two world points; the simplified waypoints ``(K, 2)`` [m] or None.

        The first and last waypoints are the exact start and goal points.
        """
        cells = astar(self.occupancy, self.world_to_grid(start_xy), self.world_to_grid(goal_xy))
        if cells is None:
            return None
        pts = self.cells_to_world(simplify_path(self.occupancy, cells))
        pts[0], pts[-1] = start_xy[:2], goal_xy[:2]
        return pts

    def path_length_m(self, start_xy: np.ndarray, goal_xy: np.ndarray) -> float | None:
        """Length [m] of the 8-connected A* path (unsimplified), or None if unreachable."""
        cells = astar(self.occupancy, self.world_to_grid(start_xy), self.world_to_grid(goal_xy))
        return None if cells is None else path_length(cells) * self.resolution


#: Occupied cells grown by a disc of ``radius_cells`` [cells]: :func:`falter_gym.planning.inflate`.
dilate = inflate


def dilate_box(occupancy: np.ndarray, radius_cells: float) -> np.ndarray:
    """Exactly :func:`dilate`, in closed form when the occupied cells form one solid axis-aligned rectangle
    (a cell is grown into iff its row and column offsets to the rectangle ``(er, ec)`` satisfy
    ``er^2 + ec^2 <= radius^2``, the disc kernel's own test); any other input goes to :func:`dilate`."""
    occ = np.asarray(occupancy, dtype=bool)
    rows, cols = np.flatnonzero(occ.any(axis=1)), np.flatnonzero(occ.any(axis=0))
    if radius_cells <= 0 or len(rows) == 0:
        return occ.copy()
    a0, a1, b0, b1 = rows[0], rows[-1], cols[0], cols[-1]
    if not occ[a0 : a1 + 1, b0 : b1 + 1].all():
        return dilate(occ, radius_cells)
    r, c = np.arange(occ.shape[0]), np.arange(occ.shape[1])
    er = np.maximum(np.maximum(a0 - r, r - a1), 0)
    ec = np.maximum(np.maximum(b0 - c, c - b1), 0)
    return (er[:, None] ** 2 + ec[None, :] ** 2) <= radius_cells**2


#: Fixed-point bits of the polygon vertices passed to ``cv2.fillConvexPoly`` (1/16 cell).
_SHIFT = 4
_CIRCLE = np.linspace(0.0, 2.0 * np.pi, 24, endpoint=False)
_CIRCLE_CS = tuple(zip(np.cos(_CIRCLE).tolist(), np.sin(_CIRCLE).tolist()))
_FEW = 4
"""Boxes up to which :func:`footprint_polygons` loops over Python floats instead of numpy."""
_CORNER_X = np.array([-1.0, 1.0, 1.0, -1.0])
_CORNER_Y = np.array([-1.0, -1.0, 1.0, 1.0])


def footprint_polygons(
    prims: Primitives,
    resolution: float,
    origin: tuple[float, float] = (0.0, 0.0),
    box_mask: np.ndarray | None = None,
    cylinder_mask: np.ndarray | None = None,
) -> list[np.ndarray]:
    """Footprints of the selected primitives, grown by half a cell, as ``(K, 2)`` int32 polygons in
    fixed-point grid pixels (``x`` = column, ``y`` = row, ``1 << 4`` units a cell): what
    :func:`rasterize` fills. Boxes are computed all at once (the same arithmetic as
    :func:`~falter_gym.envs.primitives.box_corners_xy` on each row), cylinders as 24-gons."""
    scale = (1 << _SHIFT) / resolution
    offset = np.asarray(origin)
    half = resolution / 2.0
    polys: list[np.ndarray] = []
    boxes = prims.boxes if box_mask is None else prims.boxes[np.asarray(box_mask, dtype=bool)]
    cyls = prims.cylinders if cylinder_mask is None else prims.cylinders[np.asarray(cylinder_mask, dtype=bool)]
    n = len(boxes)
    if 0 < n <= _FEW:  # one candidate obstacle (world generation's inner loop): the same arithmetic in floats
        polys.extend(_few_box_polygons(boxes, scale, (float(offset[0]), float(offset[1])), half))
    elif n:
        local = np.empty((n, 4, 2))  # corners (-hx,-hy), (hx,-hy), (hx,hy), (-hx,hy) of the grown boxes
        local[:, :, 0] = (boxes[:, 3] + half)[:, None] * _CORNER_X
        local[:, :, 1] = (boxes[:, 4] + half)[:, None] * _CORNER_Y
        c, s = np.cos(boxes[:, 6]), np.sin(boxes[:, 6])
        rot_t = np.empty((n, 2, 2))  # the boxes' rotation matrices, transposed
        rot_t[:, 0, 0], rot_t[:, 0, 1], rot_t[:, 1, 0], rot_t[:, 1, 1] = c, s, -s, c
        corners = np.matmul(local, rot_t) + boxes[:, None, :2]
        polys.extend(np.rint((corners - offset) * scale - 0.5 * (1 << _SHIFT)).astype(np.int32))
    ox, oy, shift = float(offset[0]), float(offset[1]), 0.5 * (1 << _SHIFT)
    for cx, cy, _, rad, _ in cyls.tolist():  # 24-gons, one at a time: Python floats, rounding half to even
        rr = (rad + half) / math.cos(math.pi / 24)
        poly = [
            (round((cx + rr * c - ox) * scale - shift), round((cy + rr * s - oy) * scale - shift))
            for c, s in _CIRCLE_CS
        ]
        polys.append(np.array(poly, np.int32))
    return polys


def _few_box_polygons(boxes: np.ndarray, scale: float, offset: tuple[float, float], half: float) -> list[np.ndarray]:
    """The box polygons of :func:`footprint_polygons` for a few boxes: the same operations in the same order
    on Python floats (numpy's per-call overhead dominates tiny arrays), rounding half to even like
    ``np.rint``; the sines and cosines still come from numpy, so every vertex is identical."""
    ox, oy = offset
    shift = 0.5 * (1 << _SHIFT)
    polys: list[np.ndarray] = []
    cos, sin = np.cos(boxes[:, 6]).tolist(), np.sin(boxes[:, 6]).tolist()
    for (bx, by, _, hx, hy, _, _), c, s in zip(boxes.tolist(), cos, sin):
        ax, ay = hx + half, hy + half
        poly = []
        for lx, ly in ((-ax, -ay), (ax, -ay), (ax, ay), (-ax, ay)):  # as _CORNER_X, _CORNER_Y
            x, y = (lx * c + ly * -s) + bx, (lx * s + ly * c) + by
            poly.append((round((x - ox) * scale - shift), round((y - oy) * scale - shift)))
        polys.append(np.array(poly, np.int32))
    return polys


def polygon_window(polys: list[np.ndarray], shape: tuple[int, int], margin: int = 0) -> tuple[int, int, int, int]:
    """Cell rectangle ``(row0, col0, row1, col1)`` (exclusive ends, clipped to ``shape``) holding every
    cell :func:`rasterize` can mark for ``polys``, grown by ``margin`` cells; empty when off the grid."""
    pts = polys[0] if len(polys) == 1 else np.concatenate(polys)
    lo, hi = pts.min(axis=0) >> _SHIFT, pts.max(axis=0) >> _SHIFT
    r0, c0 = max(0, int(lo[1]) - 2 - margin), max(0, int(lo[0]) - 2 - margin)
    r1, c1 = min(shape[0], int(hi[1]) + 3 + margin), min(shape[1], int(hi[0]) + 3 + margin)
    return r0, c0, max(r0, r1), max(c0, c1)


def rasterize(
    prims: Primitives,
    shape: tuple[int, int],
    resolution: float,
    origin: tuple[float, float] = (0.0, 0.0),
    box_mask: np.ndarray | None = None,
    cylinder_mask: np.ndarray | None = None,
    window: tuple[int, int, int, int] | None = None,
) -> np.ndarray:
    """Occupancy ``(rows, cols)`` of the footprints of the selected primitives.

    A cell is marked when the footprint comes within half a cell of its centre (conservative).
    With ``window = (row0, col0, row1, col1)`` only that part of the grid is computed and returned
    (the same cells as the full grid's ``[row0:row1, col0:col1]``; rasterisation is translation
    invariant for whole-cell shifts).
    """
    polys = footprint_polygons(prims, resolution, origin, box_mask, cylinder_mask)
    return fill_polygons(polys, shape, window)


def fill_polygons(
    polys: list[np.ndarray], shape: tuple[int, int], window: tuple[int, int, int, int] | None = None
) -> np.ndarray:
    """Cells of ``shape`` (or of its ``window``) covered by :func:`footprint_polygons` polygons."""
    r0, c0, r1, c1 = (0, 0, shape[0], shape[1]) if window is None else window
    grid = np.zeros((r1 - r0, c1 - c0), dtype=np.uint8)
    if grid.size:
        shift = np.array([c0 << _SHIFT, r0 << _SHIFT], dtype=np.int32)
        for px in polys:
            cv2.fillConvexPoly(grid, px - shift if window else px, 1, lineType=cv2.LINE_8, shift=_SHIFT)
    return grid.view(bool)


@dataclass
class Obstacle:
    """One clutter obstacle: its id (shared by its primitives), kind and RGBA colour."""

    obstacle_id: int
    kind: Kind
    color: tuple[float, float, float, float]


@dataclass
class World:
    """Everything static about one episode's scene.

    Attributes:
        size: floor extent ``(x, y)`` [m]; the floor spans ``[0, size_x] x [0, size_y]``.
        wall_height: height of walls and ceiling [m].
        primitives: all static bodies (walls, floor, ceiling, clutter).
        obstacles: clutter metadata by obstacle id.
        floor_map: walls and doors only (the known "abstract map", ch. 8).
        occupancy: walls plus clutter that leaves no vertical gap a copter fits through.
        start: start position ``(x, y, z)`` [m]; start_yaw [rad].
        goal: goal position ``(x, y, z)`` [m].
        route: waypoints ``(K, 2)`` [m] of the long-term 2D A* on the inflated floor map.
        shortest_path_length: 2D A* length [m] on ``occupancy`` inflated by the copter radius.
        rooms: room rectangles ``(x0, y0, x1, y1)`` [m] of procedural floors (empty otherwise).
    """

    size: tuple[float, float]
    wall_height: float
    primitives: Primitives
    floor_map: FloorMap
    occupancy: FloorMap
    start: np.ndarray
    start_yaw: float
    goal: np.ndarray
    route: np.ndarray
    shortest_path_length: float
    obstacles: list[Obstacle] = field(default_factory=list)
    name: str = "world"
    rooms: list[tuple[float, float, float, float]] = field(default_factory=list)

    def room_of(self, xy: np.ndarray) -> int | None:
        """Index of the room rectangle ``(x0, y0, x1, y1)`` [m] containing ``xy``, or None."""
        for i, (x0, y0, x1, y1) in enumerate(self.rooms):
            if x0 <= xy[0] <= x1 and y0 <= xy[1] <= y1:
                return i
        return None

    def contains(self, xyz: np.ndarray) -> bool:
        """True if a point lies inside the floor's extent and between floor and ceiling."""
        return bool(
            0.0 <= xyz[0] <= self.size[0] and 0.0 <= xyz[1] <= self.size[1] and 0.0 <= xyz[2] <= self.wall_height
        )
