"""The long-term route (thesis ch. 8): a 2D polyline from start to goal with arc-length queries."""

from __future__ import annotations

import bisect
import math

import numpy as np


class Route:
    """A polyline of waypoints ``(K, 2)`` [m] with projection and look-ahead queries."""

    def __init__(self, points: np.ndarray) -> None:
        pts = np.asarray(points, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) < 1:
            raise ValueError(f"route points must have shape (K>=1, 2), got {pts.shape}")
        if len(pts) == 1:
            pts = np.vstack([pts, pts])
        self.points = pts
        self.seg = np.diff(pts, axis=0)
        self.seg_len = np.linalg.norm(self.seg, axis=1)
        self.cum = np.concatenate([[0.0], np.cumsum(self.seg_len)])
        self.length = float(self.cum[-1])
        # The segments as Python floats for project(): a route has a handful of segments and is queried
        # every step, where a loop over floats is several times faster than numpy (same arithmetic).
        self._segments = tuple(
            zip(
                self.points[:-1, 0].tolist(),
                self.points[:-1, 1].tolist(),
                self.seg[:, 0].tolist(),
                self.seg[:, 1].tolist(),
                np.maximum(self.seg_len**2, 1e-12).tolist(),
                self.cum[:-1].tolist(),
                self.seg_len.tolist(),
            )
        )
        self._cum = self.cum.tolist()

    def project(self, xy: np.ndarray) -> tuple[float, float]:
        """Arc length [m] of the closest route point to ``xy`` and the distance [m] to it (the first
        segment wins ties)."""
        x, y = float(xy[0]), float(xy[1])
        best_s, best_d = 0.0, math.inf
        for px, py, sx, sy, l2, cum, length in self._segments:
            t = ((x - px) * sx + (y - py) * sy) / l2
            t = 0.0 if t < 0.0 else (1.0 if t > 1.0 else t)
            dx, dy = px + t * sx - x, py + t * sy - y
            d = math.sqrt(dx * dx + dy * dy)
            if d < best_d:
                best_s, best_d = cum + t * length, d
        return best_s, best_d

    def point_at(self, s: float) -> np.ndarray:
        """The route point at arc length ``s`` [m] (clamped to the ends)."""
        return np.array(self.point_at_xy(s))

    def point_at_xy(self, s: float) -> tuple[float, float]:
        """:meth:`point_at` as two Python floats (for the env's per-step state, no array)."""
        s = min(max(s, 0.0), self.length)
        i = min(max(bisect.bisect_right(self._cum, s) - 1, 0), len(self._segments) - 1)
        px, py, sx, sy, _, cum, length = self._segments[i]
        t = 0.0 if length < 1e-12 else (s - cum) / length
        return px + t * sx, py + t * sy

    def remaining(self, xy: np.ndarray) -> float:
        """Route length ahead of the projection of ``xy`` plus the distance to the route [m]."""
        s, d = self.project(xy)
        return self.length - s + d

    def waypoint(self, xy: np.ndarray, lookahead: float) -> np.ndarray:
        """The route point ``lookahead`` [m] ahead of the projection of ``xy``."""
        s, _ = self.project(xy)
        return self.point_at(s + lookahead)
