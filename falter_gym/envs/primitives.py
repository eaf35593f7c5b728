"""Static scene primitives shared by the world generator, the pybullet scene and the depth backends.

Every static body of a world is an axis-aligned-in-z primitive: a box rotated about the vertical axis,
or an upright cylinder. They are stored as plain numpy arrays so that vectorised ray casting and
rasterisation need no Python loop over bodies.

Box array, shape ``(N, 7)``, one row per box, columns (all SI units)::

    0 cx [m]  1 cy [m]  2 cz [m]   centre in the world frame
    3 hx [m]  4 hy [m]  5 hz [m]   half extents along the box's own axes
    6 yaw [rad]                     rotation about world +z

Cylinder array, shape ``(M, 5)``, one row per upright cylinder::

    0 cx [m]  1 cy [m]  2 cz [m]   centre in the world frame
    3 radius [m]  4 hz [m]          radius and half height
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum

import numpy as np

BOX_COLUMNS = 7
CYLINDER_COLUMNS = 5


class Kind(str, Enum):
    """What a primitive represents; used for colours, statistics and ground-truth labels."""

    WALL = "wall"
    FLOOR = "floor"
    CEILING = "ceiling"
    BOX = "box"
    PILLAR = "pillar"
    TABLE = "table"
    HANGING = "hanging"
    LOW = "low"


@dataclass
class Primitives:
    """A bag of boxes and cylinders with a kind label and an obstacle id per primitive.

    ``box_ids`` / ``cylinder_ids`` group primitives into obstacles (a table is five boxes with one id);
    walls, floor and ceiling have id ``-1``.
    """

    boxes: np.ndarray = field(default_factory=lambda: np.zeros((0, BOX_COLUMNS)))
    box_kinds: list[Kind] = field(default_factory=list)
    box_ids: list[int] = field(default_factory=list)
    cylinders: np.ndarray = field(default_factory=lambda: np.zeros((0, CYLINDER_COLUMNS)))
    cylinder_kinds: list[Kind] = field(default_factory=list)
    cylinder_ids: list[int] = field(default_factory=list)

    def add_box(
        self,
        centre: tuple[float, float, float],
        half_extents: tuple[float, float, float],
        kind: Kind,
        yaw: float = 0.0,
        obstacle_id: int = -1,
    ) -> None:
        """Append a box; ``centre`` and ``half_extents`` in [m], ``yaw`` in [rad]."""
        if min(half_extents) <= 0.0:
            raise ValueError(f"box half_extents must be > 0, got {half_extents}")
        row = np.array([[*centre, *half_extents, yaw]], dtype=float)
        self.boxes = np.concatenate((self.boxes, row))
        self.box_kinds.append(Kind(kind))
        self.box_ids.append(obstacle_id)

    def add_cylinder(
        self,
        centre: tuple[float, float, float],
        radius: float,
        half_height: float,
        kind: Kind,
        obstacle_id: int = -1,
    ) -> None:
        """Append an upright cylinder; all values in [m]."""
        if radius <= 0.0 or half_height <= 0.0:
            raise ValueError(f"cylinder radius and half_height must be > 0, got {radius}, {half_height}")
        row = np.array([[*centre, radius, half_height]], dtype=float)
        self.cylinders = np.concatenate((self.cylinders, row))
        self.cylinder_kinds.append(Kind(kind))
        self.cylinder_ids.append(obstacle_id)

    def extend(self, other: Primitives) -> None:
        """Append all primitives of ``other``."""
        self.boxes = np.concatenate((self.boxes, other.boxes))
        self.box_kinds += other.box_kinds
        self.box_ids += other.box_ids
        self.cylinders = np.concatenate((self.cylinders, other.cylinders))
        self.cylinder_kinds += other.cylinder_kinds
        self.cylinder_ids += other.cylinder_ids

    @property
    def n_boxes(self) -> int:
        return int(self.boxes.shape[0])

    @property
    def n_cylinders(self) -> int:
        return int(self.cylinders.shape[0])


def box_corners_xy(box: np.ndarray) -> np.ndarray:
    """The four footprint corners ``(4, 2)`` [m] of one box row, counter-clockwise."""
    cx, cy, _, hx, hy, _, yaw = box
    local = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])
    c, s = np.cos(yaw), np.sin(yaw)
    rot = np.array([[c, -s], [s, c]])
    return local @ rot.T + np.array([cx, cy])


def _outside(points: np.ndarray, prims: Primitives) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """How far [m] each point ``(T, 3)`` lies outside each primitive, per axis: for the boxes
    ``(T, n_boxes, 3)`` along the box's own (yawed) axes, for the cylinders radially ``(T, n_cylinders)``
    and vertically ``(T, n_cylinders)``; 0 where inside the primitive's extent along that axis."""
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    box_out = np.zeros((len(pts), prims.n_boxes, 3))
    radial, vertical = np.zeros((len(pts), prims.n_cylinders)), np.zeros((len(pts), prims.n_cylinders))
    boxes = prims.boxes
    if len(boxes):
        rel = pts[:, None, :] - boxes[None, :, :3]
        c, s = np.cos(boxes[:, 6]), np.sin(boxes[:, 6])
        local = np.stack([c * rel[..., 0] + s * rel[..., 1], -s * rel[..., 0] + c * rel[..., 1], rel[..., 2]], -1)
        box_out = np.maximum(np.abs(local) - boxes[None, :, 3:6], 0.0)
    cyl = prims.cylinders
    if len(cyl):
        radial = np.hypot(pts[:, None, 0] - cyl[None, :, 0], pts[:, None, 1] - cyl[None, :, 1]) - cyl[None, :, 3]
        vertical = np.abs(pts[:, None, 2] - cyl[None, :, 2]) - cyl[None, :, 4]
        radial, vertical = np.maximum(radial, 0.0), np.maximum(vertical, 0.0)
    return box_out, radial, vertical


def primitive_distances(points: np.ndarray, prims: Primitives) -> tuple[np.ndarray, np.ndarray]:
    """Distance [m] from each point ``(T, 3)`` to the surface of each box ``(T, n_boxes)`` (rotated about z)
    and of each upright cylinder ``(T, n_cylinders)``; 0 inside a primitive."""
    box_out, radial, vertical = _outside(points, prims)
    return np.linalg.norm(box_out, axis=-1), np.hypot(radial, vertical)


def body_gap(points: np.ndarray, prims: Primitives, radius: float, half_height: float) -> np.ndarray:
    """The gap [m] between an upright cylinder of ``radius`` and ``half_height`` [m] centred at each point
    ``(T, 3)`` (the copter's guard cylinder) and the nearest primitive, ``(T,)``: per primitive the larger of
    the horizontal gap (footprint distance minus ``radius``) and the vertical gap (minus ``half_height``).
    Both are prisms along z, so a gap below 0 is exactly an overlap; ``inf`` without primitives."""
    box_out, radial, vertical = _outside(points, prims)
    box_gap = np.maximum(np.hypot(box_out[..., 0], box_out[..., 1]) - radius, box_out[..., 2] - half_height)
    cyl_gap = np.maximum(radial - radius, vertical - half_height)
    every = np.hstack([box_gap, cyl_gap])
    return every.min(axis=1) if every.shape[1] else np.full(len(every), np.inf)
