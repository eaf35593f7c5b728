"""Blob detection on the binary depth image (thesis ch. 5.5): OpenCV connected components, which
replace the thesis's cvBlobsLib."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np


@dataclass(frozen=True)
class Blob:
    """One connected obstacle region: bounding box ``(x, y, w, h)`` [px], area [px], median depth [m]."""

    box: tuple[int, int, int, int]
    area: int
    median_depth_m: float | None


def _components(binary: np.ndarray, connectivity: int) -> tuple[int, np.ndarray, np.ndarray]:
    if connectivity not in (4, 8):
        raise ValueError(f"connectivity must be 4 or 8, got {connectivity}")
    mask = (np.asarray(binary) > 0).astype(np.uint8)
    n, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=connectivity)
    return n, labels, stats


def detect_blobs(
    binary: np.ndarray, depth_m: np.ndarray | None = None, min_area: int = 1, connectivity: int = 8
) -> list[Blob]:
    """Connected components of the non-zero pixels of ``binary`` with at least ``min_area`` [px].

    ``depth_m`` (same shape, [m]) adds each blob's median depth.
    """
    n, labels, stats = _components(binary, connectivity)
    blobs = []
    for i in range(1, n):
        x, y, w, h, area = (int(v) for v in stats[i])
        if area < min_area:
            continue
        med = float(np.median(depth_m[labels == i])) if depth_m is not None else None
        blobs.append(Blob((x, y, w, h), area, med))
    return blobs


def remove_small_blobs(binary: np.ndarray, min_area: int, connectivity: int = 8) -> np.ndarray:
    """``binary`` (uint8 0/255) without the connected obstacle regions smaller than ``min_area`` [px]
    (noise specks and dropouts), so that they neither freeze nor steer the planner."""
    if min_area <= 1:
        return np.asarray(binary, dtype=np.uint8)
    n, labels, stats = _components(binary, connectivity)
    keep = stats[:, cv2.CC_STAT_AREA] >= min_area
    keep[0] = False
    return np.where(keep[labels], 255, 0).astype(np.uint8)
