"""A 2.5D obstacle memory for the situational planner: depth points accumulated in an odometry frame
as hit counts per floor cell and height band, so obstacles stay known after they leave the narrow
field of view (beyond the thesis, whose planner forgot everything between frames).

The map is a fixed square grid centred on the odometry origin. Band ``k`` counts obstacle points with
height in ``[centre_k - half_k, centre_k + half_k]`` [m]; a copter flying at ``centre_k`` collides with
exactly those points (its half height plus a margin is ``half_k``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass
class ObstacleMap:
    """Hit counts ``(bands, n, n)`` on a square grid of ``resolution`` [m], centred on (0, 0)."""

    counts: np.ndarray
    resolution: float
    band_centres: tuple[float, ...]
    band_half: float
    seen: np.ndarray | None = None
    known: np.ndarray | None = None
    """``(n, n)`` bool: cells of walls known in advance (the floor map), occupied and seen in every band."""

    @classmethod
    def empty(cls, extent: float, resolution: float, band_centres: tuple[float, ...], band_half: float) -> ObstacleMap:
        n = int(math.ceil(extent / resolution))
        return cls(
            np.zeros((len(band_centres), n, n), np.uint16),
            resolution,
            tuple(band_centres),
            band_half,
            np.zeros((len(band_centres), n, n), bool),
        )

    def mark_seen(self, xy: np.ndarray, band: int | None = None) -> None:
        """Mark the cells of ``(N, 2)`` odometry points [m] as observed in ``band`` (all bands if None)."""
        assert self.seen is not None
        rc = self._cells(xy)
        if band is None:
            self.seen[:, rc[:, 0], rc[:, 1]] = True
        else:
            self.seen[band, rc[:, 0], rc[:, 1]] = True

    def add_known(self, xy: np.ndarray) -> None:
        """Mark the cells of ``(N, 2)`` odometry points [m] as known obstacles (full height: every band)."""
        if self.known is None:
            self.known = np.zeros(self.counts.shape[1:], bool)
        rc = self._cells(xy)
        self.known[rc[:, 0], rc[:, 1]] = True

    def _cells(self, xy: np.ndarray) -> np.ndarray:
        """``(M, 2)`` cells of the ``(N, 2)`` odometry points [m] that lie on the map."""
        rc = self.to_cell(np.asarray(xy, float).reshape(-1, 2))
        return rc[((rc >= 0) & (rc < self.size)).all(axis=1)]

    @property
    def size(self) -> int:
        return int(self.counts.shape[1])

    def to_cell(self, xy: np.ndarray) -> np.ndarray:
        """``(..., 2)`` odometry points [m] -> ``(..., 2)`` integer ``(row, col)`` cells (row ~ y)."""
        half = self.size // 2
        a = np.asarray(xy, float)
        if a.shape == (2,):  # one point (the planner's most frequent call): the same floor, in Python floats
            res = self.resolution
            return np.array((math.floor(a[1] / res) + half, math.floor(a[0] / res) + half), np.int64)
        return np.floor(a[..., ::-1] / self.resolution).astype(np.int64) + half

    def cell(self, xy: np.ndarray) -> tuple[int, int]:
        """:meth:`to_cell` of one odometry point ``(2,)`` [m] as Python ints ``(row, col)`` (the same floor)."""
        half, res = self.size // 2, self.resolution
        return math.floor(float(xy[1]) / res) + half, math.floor(float(xy[0]) / res) + half

    def to_xy(self, rc: np.ndarray) -> np.ndarray:
        """``(..., 2)`` cells -> ``(..., 2)`` odometry points [m] at cell centres."""
        half = self.size // 2
        return ((np.asarray(rc, float) - half + 0.5) * self.resolution)[..., ::-1]

    def add_points(self, points: np.ndarray) -> None:
        """Count ``(N, 3)`` odometry-frame obstacle points [m] into their cells and bands."""
        if len(points) == 0:
            return
        rc = self.to_cell(points[:, :2])
        ok = ((rc >= 0) & (rc < self.size)).all(axis=1)
        rc, z = rc[ok], points[ok, 2]
        for k, centre in enumerate(self.band_centres):
            sel = np.abs(z - centre) <= self.band_half
            if sel.any():
                cells, hits = np.unique(rc[sel, 0] * self.size + rc[sel, 1], return_counts=True)
                self.counts[k].flat[cells] += hits.astype(self.counts.dtype)

    def window(
        self, band: int, centre_xy: np.ndarray, half_cells: int, min_hits: int, unseen_blocks: bool = False
    ) -> tuple[np.ndarray, np.ndarray]:
        """Occupied cells ``(2h+1, 2h+1)`` bool of one band around ``centre_xy`` and the window's corner cell.

        Known cells (:meth:`add_known`) are occupied in every band. With ``unseen_blocks`` never-observed
        cells count as occupied too (plan only through known space)."""
        c = self.to_cell(centre_xy)
        lo = c - half_cells
        out = np.ones((2 * half_cells + 1, 2 * half_cells + 1), bool)  # off-map counts as occupied
        r0, c0 = max(lo[0], 0), max(lo[1], 0)
        r1, c1 = min(lo[0] + out.shape[0], self.size), min(lo[1] + out.shape[1], self.size)
        if r1 > r0 and c1 > c0:
            occ = self.counts[band, r0:r1, c0:c1] >= min_hits
            if self.known is not None:
                occ |= self.known[r0:r1, c0:c1]
            if unseen_blocks and self.seen is not None:
                occ = occ | ~self.seen[band, r0:r1, c0:c1]
            out[r0 - lo[0] : r1 - lo[0], c0 - lo[1] : c1 - lo[1]] = occ
        return out, lo


def odometry_step(yaw: float, yaw_rate_prev: float, yaw_rate: float, dt: float) -> float:
    """Dead-reckoned yaw [rad] after ``dt`` [s] by the trapezoid rule on the measured yaw rates [rad/s]."""
    return yaw + 0.5 * (yaw_rate_prev + yaw_rate) * dt


def rotate_z(v: np.ndarray, yaw: float) -> np.ndarray:
    """Rotate ``(..., 3)`` (or ``(..., 2)``) vectors by ``yaw`` [rad] about +z."""
    c, s = math.cos(yaw), math.sin(yaw)
    v = np.asarray(v, float)
    out = v.copy()
    out[..., 0] = c * v[..., 0] - s * v[..., 1]
    out[..., 1] = s * v[..., 0] + c * v[..., 1]
    return out
