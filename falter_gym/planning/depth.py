"""Depth-image preprocessing (thesis ch. 4.3.5, 4.3.6, 7.1).

The simulated Kinect clamps every depth to ``[0.9, 3.0] m`` (ch. 7.1): farther reads 3.0, nearer reads
0.9. The binary depth image then marks obstacles within range with 255 and free space with 0; the
planner searches the zeros.
"""

from __future__ import annotations

import numpy as np

NEAR_M = 0.9
"""Near end of the working range [m] (ch. 4.3.5)."""
FAR_M = 3.0
"""Far end of the working range [m] (ch. 4.3.5)."""
FAR_EPS_M = 1e-4
"""Tolerance below ``far_m`` [m]: far above float32 round-off (~1e-6 m at 3 m), far below the uint8
observation's quantisation step ``2.1 / 255 ~ 8e-3 m``, so a saturated pixel decoded from uint8 still
reads free."""


def clamp_depth(depth_m: np.ndarray, near_m: float = NEAR_M, far_m: float = FAR_M) -> np.ndarray:
    """Clamp depths to the working range ``[near_m, far_m]`` [m] (ch. 7.1).

    NaN (no return, dropout) is mapped to ``near_m``: an unknown pixel is treated as a near obstacle,
    like the thesis's zero-flagged reading that the post-processing raises to 0.9 m.

    Args:
        depth_m: depth image [m], any shape.
        near_m: near end of the range [m].
        far_m: far end of the range [m].

    Returns:
        Float array of the same shape [m].
    """
    d = np.asarray(depth_m, dtype=float)
    return np.clip(np.where(np.isnan(d), near_m, d), near_m, far_m)


def binary_depth(
    depth_m: np.ndarray,
    far_m: float = FAR_M,
    *,
    near_m: float = NEAR_M,
    eps_m: float = FAR_EPS_M,
) -> np.ndarray:
    """Binary depth image (ch. 4.3.6, DESIGN.md): 255 = obstacle within range, 0 = free.

    A pixel is an obstacle when its clamped depth is ``< far_m - eps_m``; nearer-than-``near_m``
    readings clamp to ``near_m`` and so are obstacles, never free; NaN counts as an obstacle.

    Args:
        depth_m: depth image [m], e.g. ``(H, W)``.
        far_m: far end of the range [m]; anything at or beyond it is free.
        near_m: near end of the range [m] used for clamping.
        eps_m: tolerance [m] so that a saturated ``far_m`` reading with round-off stays free.

    Returns:
        ``uint8`` array of the input's shape with values in {0, 255}.
    """
    threshold = far_m - eps_m
    if near_m < threshold:  # then clamping changes no pixel's side: only "not at or beyond the threshold"
        # is tested, in float64 as after clamping (NaN: not at or beyond it, an obstacle)
        far = np.asarray(depth_m, dtype=float) >= threshold
        return np.where(far, 0, 255).astype(np.uint8)
    clamped = clamp_depth(depth_m, near_m, far_m)
    return np.where(clamped < threshold, 255, 0).astype(np.uint8)
