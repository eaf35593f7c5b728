"""Cheap pre-filter for contact queries: which static primitives can be within a distance of a sphere.

:class:`falter_gym.envs.scene.Scene` reproduces Bullet's contact reporting between the copter and every
primitive with an exact pybullet query per primitive, but only for the primitives this module cannot
rule out: a primitive whose exact Euclidean distance to the copter's bounding sphere exceeds the contact
threshold cannot produce a contact. In free flight no primitive is that close, so no query runs; and
while the copter stays inside the ball around the last tested point that the nearest primitive leaves
free, not even this test runs.
"""

from __future__ import annotations

import math

import numpy as np

from falter_gym.jit import jit as _jit


@_jit
def _candidates(x, y, z, boxes, box_reach, cylinders, cyl_reach, out):  # type: ignore[no-untyped-def]
    """Indices (boxes first, then ``n_boxes + j`` for cylinders) of the primitives whose distance to the
    point ``(x, y, z)`` is at most their ``reach``, written to ``out``; returns their count and the
    clearance ``min(distance - reach)`` over all primitives (> 0 when there is none).

    ``boxes`` rows: cx, cy, cz, hx, hy, hz, cos(yaw), sin(yaw); ``cylinders`` rows: cx, cy, cz, r, hz.
    """
    n = 0
    clearance = np.inf
    nb = boxes.shape[0]
    for i in range(nb):
        dx, dy, dz = x - boxes[i, 0], y - boxes[i, 1], z - boxes[i, 2]
        c, s = boxes[i, 6], boxes[i, 7]
        lx = abs(c * dx + s * dy) - boxes[i, 3]
        ly = abs(-s * dx + c * dy) - boxes[i, 4]
        lz = abs(dz) - boxes[i, 5]
        gap = math.sqrt(max(lx, 0.0) ** 2 + max(ly, 0.0) ** 2 + max(lz, 0.0) ** 2) - box_reach[i]
        clearance = min(clearance, gap)
        if gap <= 0.0:
            out[n] = i
            n += 1
    for j in range(cylinders.shape[0]):
        radial = math.hypot(x - cylinders[j, 0], y - cylinders[j, 1]) - cylinders[j, 3]
        axial = abs(z - cylinders[j, 2]) - cylinders[j, 4]
        gap = math.sqrt(max(radial, 0.0) ** 2 + max(axial, 0.0) ** 2) - cyl_reach[j]
        clearance = min(clearance, gap)
        if gap <= 0.0:
            out[n] = nb + j
            n += 1
    return n, clearance


class ProximityFilter:
    """Primitives of a world that may lie within ``reach`` [m] of a point.

    Args:
        boxes: ``(N, 7)`` box rows (see :mod:`falter_gym.envs.primitives`).
        cylinders: ``(M, 5)`` cylinder rows.
        box_reach, cylinder_reach: per-primitive distance [m] (e.g. a bounding-sphere radius plus a
            contact threshold) within which a primitive counts as a candidate.
    """

    def __init__(
        self, boxes: np.ndarray, cylinders: np.ndarray, box_reach: np.ndarray, cylinder_reach: np.ndarray
    ) -> None:
        b = np.asarray(boxes, dtype=float).reshape(-1, 7)
        self.boxes = np.ascontiguousarray(np.column_stack([b[:, :6], np.cos(b[:, 6]), np.sin(b[:, 6])]))
        self.cylinders = np.ascontiguousarray(np.asarray(cylinders, dtype=float).reshape(-1, 5))
        self.box_reach = np.ascontiguousarray(box_reach, dtype=float)
        self.cylinder_reach = np.ascontiguousarray(cylinder_reach, dtype=float)
        self._out = np.empty(len(self.boxes) + len(self.cylinders), dtype=np.int64)
        self._none = self._out[:0]
        # A ball around the last query point that holds no candidate for any point inside it: every
        # primitive is farther than its reach by at least the ball's radius (triangle inequality).
        self._free_centre = (math.inf, math.inf, math.inf)
        self._free_radius = 0.0

    def candidates(self, point: tuple[float, float, float] | np.ndarray) -> np.ndarray:
        """Indices (boxes, then ``n_boxes + j`` for cylinder ``j``) of the primitives within reach."""
        x, y, z = float(point[0]), float(point[1]), float(point[2])
        cx, cy, cz = self._free_centre
        if (x - cx) ** 2 + (y - cy) ** 2 + (z - cz) ** 2 < self._free_radius**2:
            return self._none
        n, clearance = _candidates(x, y, z, self.boxes, self.box_reach, self.cylinders, self.cylinder_reach, self._out)
        if n:
            self._free_radius = 0.0
            return self._out[:n].copy()
        self._free_centre, self._free_radius = (x, y, z), clearance
        return self._none
