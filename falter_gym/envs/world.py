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

from falter_gym.envs.primitives import Kind, Primitives, box_corners_xy
from falter_gym.planning import astar, inflate, path_length, simplify_path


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
        """A copy with obstacles grown by ``radius_m`` [m]."""
        return FloorMap(inflate(self.occupancy, radius_m / self.resolution), self.resolution, self.origin)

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


def rasterize(
    prims: Primitives,
    shape: tuple[int, int],
    resolution: float,
    origin: tuple[float, float] = (0.0, 0.0),
    box_mask: np.ndarray | None = None,
    cylinder_mask: np.ndarray | None = None,
) -> np.ndarray:
    """Occupancy ``(rows, cols)`` of the footprints of the selected primitives.

    A cell is marked when the footprint comes within half a cell of its centre (conservative).
    """
    grid = np.zeros(shape, dtype=np.uint8)
    shift = 4
    scale = (1 << shift) / resolution

    def to_px(xy: np.ndarray) -> np.ndarray:
        px = (xy - np.asarray(origin)) * scale - 0.5 * (1 << shift)
        return np.rint(px).astype(np.int32)

    half = resolution / 2.0
    for i in range(prims.n_boxes):
        if box_mask is not None and not box_mask[i]:
            continue
        row = prims.boxes[i].copy()
        row[3] += half
        row[4] += half
        cv2.fillConvexPoly(grid, to_px(box_corners_xy(row)), 1, lineType=cv2.LINE_8, shift=shift)
    for i in range(prims.n_cylinders):
        if cylinder_mask is not None and not cylinder_mask[i]:
            continue
        cx, cy, _, rad, _ = prims.cylinders[i]
        ang = np.linspace(0.0, 2.0 * np.pi, 24, endpoint=False)
        rr = (rad + half) / math.cos(math.pi / 24)
        poly = np.stack([cx + rr * np.cos(ang), cy + rr * np.sin(ang)], axis=1)
        cv2.fillConvexPoly(grid, to_px(poly), 1, lineType=cv2.LINE_8, shift=shift)
    return grid.astype(bool)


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
