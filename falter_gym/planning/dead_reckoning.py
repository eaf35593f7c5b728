"""Dead-reckoning localisation of the long-term planner (thesis ch. 8, eq. 8.1).

``X_curr = V_initial t + 1/2 a t^2 + X_old``: the thesis integrates a planned velocity profile of
1.5 m/s with zero acceleration and 0.5 s sampling; the error is additive (fig. 8.4).
"""

from __future__ import annotations

import numpy as np


def dead_reckon(
    position: np.ndarray | float,
    velocity: np.ndarray | float,
    dt: float,
    acceleration: np.ndarray | float = 0.0,
) -> np.ndarray:
    """One step of eq. 8.1: ``X = V dt + 1/2 a dt^2 + X_old``.

    Args:
        position: previous position ``X_old`` [m], any shape (e.g. ``(2,)`` or ``(3,)``).
        velocity: velocity at the start of the step ``V`` [m/s], broadcastable with ``position``.
        dt: sampling time ``t`` [s].
        acceleration: constant acceleration during the step ``a`` [m/s^2], broadcastable.

    Returns:
        The new position [m] as a float array.
    """
    x = np.asarray(position, dtype=float)
    v = np.asarray(velocity, dtype=float)
    a = np.asarray(acceleration, dtype=float)
    return v * dt + 0.5 * a * dt**2 + x


def dead_reckon_track(
    start: np.ndarray,
    velocities: np.ndarray,
    dt: float,
    accelerations: np.ndarray | float = 0.0,
) -> np.ndarray:
    """Apply eq. 8.1 along a velocity profile (vectorised with a cumulative sum).

    Args:
        start: ``(D,)`` initial position [m].
        velocities: ``(N, D)`` velocity at the start of each step [m/s].
        dt: sampling time per step [s].
        accelerations: ``(N, D)`` (or broadcastable) acceleration during each step [m/s^2].

    Returns:
        ``(N + 1, D)`` positions [m]: the start, then the position after each step.
    """
    x0 = np.asarray(start, dtype=float).reshape(-1)
    v = np.asarray(velocities, dtype=float).reshape(-1, x0.size)
    a = np.broadcast_to(np.asarray(accelerations, dtype=float), v.shape)
    increments = dead_reckon(np.zeros_like(v), v, dt, a)
    return np.vstack([x0[None, :], x0[None, :] + np.cumsum(increments, axis=0)])
