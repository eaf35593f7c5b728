"""The long-term route (thesis ch. 8): a 2D polyline from start to goal with arc-length queries."""

from __future__ import annotations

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

    def project(self, xy: np.ndarray) -> tuple[float, float]:
        """Arc length [m] of the closest route point to ``xy`` and the distance [m] to it."""
        rel = np.asarray(xy[:2], dtype=float) - self.points[:-1]
        denom = np.maximum(self.seg_len**2, 1e-12)
        t = np.clip(np.einsum("ij,ij->i", rel, self.seg) / denom, 0.0, 1.0)
        closest = self.points[:-1] + t[:, None] * self.seg
        dist = np.linalg.norm(closest - xy[:2], axis=1)
        i = int(np.argmin(dist))
        return float(self.cum[i] + t[i] * self.seg_len[i]), float(dist[i])

    def point_at(self, s: float) -> np.ndarray:
        """The route point at arc length ``s`` [m] (clamped to the ends)."""
        s = min(max(s, 0.0), self.length)
        i = int(np.clip(np.searchsorted(self.cum, s, side="right") - 1, 0, len(self.seg) - 1))
        t = 0.0 if self.seg_len[i] < 1e-12 else (s - self.cum[i]) / self.seg_len[i]
        return self.points[i] + t * self.seg[i]

    def remaining(self, xy: np.ndarray) -> float:
        """Route length ahead of the projection of ``xy`` plus the distance to the route [m]."""
        s, d = self.project(xy)
        return self.length - s + d

    def waypoint(self, xy: np.ndarray, lookahead: float) -> np.ndarray:
        """The route point ``lookahead`` [m] ahead of the projection of ``xy``."""
        s, _ = self.project(xy)
        return self.point_at(s + lookahead)
