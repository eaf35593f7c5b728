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


def primitive_distances(points: np.ndarray, prims: Primitives) -> tuple[np.ndarray, np.ndarray]:
    """Distance [m] from each point ``(T, 3)`` to the surface of each box ``(T, n_boxes)`` (rotated about z)
    and of each upright cylinder ``(T, n_cylinders)``; 0 inside a primitive."""
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    box_d, cyl_d = np.zeros((len(pts), prims.n_boxes)), np.zeros((len(pts), prims.n_cylinders))
    boxes = prims.boxes
    if len(boxes):
        rel = pts[:, None, :] - boxes[None, :, :3]
        c, s = np.cos(boxes[:, 6]), np.sin(boxes[:, 6])
        local = np.stack([c * rel[..., 0] + s * rel[..., 1], -s * rel[..., 0] + c * rel[..., 1], rel[..., 2]], -1)
        outside = np.maximum(np.abs(local) - boxes[None, :, 3:6], 0.0)
        box_d = np.linalg.norm(outside, axis=-1)
    cyl = prims.cylinders
    if len(cyl):
        radial = np.hypot(pts[:, None, 0] - cyl[None, :, 0], pts[:, None, 1] - cyl[None, :, 1]) - cyl[None, :, 3]
        vertical = np.abs(pts[:, None, 2] - cyl[None, :, 2]) - cyl[None, :, 4]
        cyl_d = np.hypot(np.maximum(radial, 0.0), np.maximum(vertical, 0.0))
    return box_d, cyl_d
