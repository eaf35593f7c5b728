"""Blob detection on the binary depth image (thesis ch. 5.5): OpenCV connected components, which
replace the thesis's cvBlobsLib (the labelling algorithm of ch. 5.5 is what
``cv2.connectedComponentsWithStats`` implements)."""

from __future__ import annotations

import cv2
import numpy as np

from falter_gym.perception.detection import Detection, components, detect_components
from falter_gym.planning.depth import FAR_M, NEAR_M, binary_depth

#: Former name of :class:`~falter_gym.perception.detection.Detection` (same fields).
Blob = Detection

#: Default smallest blob [px] of :func:`detect_depth_blobs`: smaller regions are noise specks and
#: dropouts (about 0.1 % of a 320x240 frame).
DEFAULT_MIN_BLOB_AREA = 80


def detect_blobs(
    binary: np.ndarray, depth_m: np.ndarray | None = None, min_area: int = 1, connectivity: int = 8
) -> list[Detection]:
    """Connected components of the non-zero pixels of ``binary`` with at least ``min_area`` [px].

    ``depth_m`` (same shape, [m]) adds each blob's median depth.
    """
    return detect_components(binary, depth_m, min_area=min_area, connectivity=connectivity)


def detect_depth_blobs(
    depth_m: np.ndarray,
    far_m: float = FAR_M,
    near_m: float = NEAR_M,
    min_area: int = DEFAULT_MIN_BLOB_AREA,
    connectivity: int = 8,
) -> list[Detection]:
    """The thesis's technique (ch. 5.5): blobs of the binary depth image (obstacle = depth below
    ``far_m`` [m], ch. 4.3.6) of at least ``min_area`` [px], each with its median depth [m]."""
    depth = np.asarray(depth_m, dtype=float)
    if depth.ndim != 2:
        raise ValueError(f"depth_m must be a (H, W) depth image [m], got shape {depth.shape}")
    return detect_blobs(binary_depth(depth, far_m, near_m=near_m), depth, min_area, connectivity)


def remove_small_blobs(binary: np.ndarray, min_area: int, connectivity: int = 8) -> np.ndarray:
    """``binary`` (uint8 0/255) without the connected obstacle regions smaller than ``min_area`` [px]
    (noise specks and dropouts), so that they neither freeze nor steer the planner."""
    if min_area <= 1:
        return np.asarray(binary, dtype=np.uint8)
    n, labels, stats = components(binary, connectivity)
    lut = np.where(stats[:, cv2.CC_STAT_AREA] >= min_area, 255, 0).astype(np.uint8)  # per label
    lut[0] = 0
    return lut[labels]
