"""Cubic smoothing of a planned path (thesis ch. 6.2, eq. 6.4, fig. 6.10/6.11).

Between two consecutive path points ``p1``, ``p2`` with neighbours ``p0`` (before) and ``p3`` (after),
eq. 6.4 evaluates ``a0 mu^3 + a1 mu^2 + a2 mu + a3`` at ``mu = 0, 0.1, ..., 0.9`` with the coefficients
exactly as printed in the thesis::

    a0 = p3 - p2 - p0 + p1
    a1 = p0 - p1 - a0
    a2 = p2 - p0
    a3 = p1

(At ``mu = 1`` the sum is ``p2``, so consecutive segments join.) At the ends the missing neighbour is
the end point itself. The curve passes through every path point.
"""

from __future__ import annotations

import numpy as np


def cubic_coefficients(
    p0: np.ndarray, p1: np.ndarray, p2: np.ndarray, p3: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Coefficients ``(a0, a1, a2, a3)`` of eq. 6.4 for the segment ``p1 -> p2`` (broadcasting)."""
    p0, p1, p2, p3 = (np.asarray(p, dtype=float) for p in (p0, p1, p2, p3))
    a0 = p3 - p2 - p0 + p1
    a1 = p0 - p1 - a0
    a2 = p2 - p0
    a3 = p1
    return a0, a1, a2, a3


def cubic_interpolate(points: np.ndarray, steps: int = 10) -> np.ndarray:
    """Densify a path with eq. 6.4, ``steps`` points per segment (``mu = i / steps``), plus the last point.

    Args:
        points: ``(N, D)`` path points, e.g. the ``(N, 3)`` camera-frame path [m].
        steps: points per segment, 10 in the thesis.

    Returns:
        ``((N - 1) * steps + 1, D)`` points in the units of ``points``; a copy for ``N <= 1``.
    """
    if steps < 1:
        raise ValueError(f"steps must be >= 1, got {steps}")
    p = np.asarray(points, dtype=float)
    if p.ndim != 2:
        raise ValueError(f"points must be (N, D), got shape {p.shape}")
    if len(p) <= 1:
        return p.copy()
    padded = np.vstack([p[:1], p, p[-1:]])
    a0, a1, a2, a3 = cubic_coefficients(padded[:-3], padded[1:-2], padded[2:-1], padded[3:])
    mu = (np.arange(steps, dtype=float) / steps)[None, :, None]
    curve = a0[:, None] * mu**3 + a1[:, None] * mu**2 + a2[:, None] * mu + a3[:, None]
    return np.vstack([curve.reshape(-1, p.shape[1]), p[-1:]])
