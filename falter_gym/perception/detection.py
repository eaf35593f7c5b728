"""The detection type every technique of thesis ch. 5 returns, and helpers they share."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

#: Pixel connectivities OpenCV's connected components accept.
CONNECTIVITIES = (4, 8)


@dataclass(frozen=True)
class Detection:
    """One detected obstacle region.

    Attributes:
        box: bounding box ``(x, y, w, h)`` [px]; ``x`` is the left column, ``y`` the top row.
        area: the region's area [px] (its pixel count; a Haar detection's box area).
        median_depth_m: median depth [m] over the region where a depth image was given, else None.
    """

    box: tuple[int, int, int, int]
    area: int
    median_depth_m: float | None


def check_image(image: np.ndarray, name: str = "image", channels: tuple[int, ...] = (1, 3)) -> np.ndarray:
    """``image`` as a uint8 array, gray ``(H, W)`` or colour ``(H, W, 3)``; ValueError naming ``name`` else."""
    arr = np.asarray(image)
    n = 1 if arr.ndim == 2 else arr.shape[-1] if arr.ndim == 3 else 0
    if arr.dtype != np.uint8 or n not in channels or min(arr.shape[:2], default=0) == 0:
        allowed = " or ".join({1: "(H, W)", 3: "(H, W, 3)"}[c] for c in channels)
        raise ValueError(f"{name} must be a uint8 array of shape {allowed}, got {arr.dtype} {arr.shape}")
    return arr


def to_gray(image: np.ndarray, name: str = "image") -> np.ndarray:
    """uint8 gray ``(H, W)`` of a gray or RGB image."""
    arr = check_image(image, name)
    return arr if arr.ndim == 2 else cv2.cvtColor(arr, cv2.COLOR_RGB2GRAY)


def check_depth(depth_m: np.ndarray | None, shape: tuple[int, ...]) -> np.ndarray | None:
    """``depth_m`` as a float array of the image's ``(H, W)`` shape (or None)."""
    if depth_m is None:
        return None
    d = np.asarray(depth_m, dtype=float)
    if d.shape != tuple(shape[:2]):
        raise ValueError(f"depth_m must have the image's shape {tuple(shape[:2])}, got {d.shape}")
    return d


def check_positive(value: float, name: str, minimum: float = 0.0) -> None:
    """ValueError naming ``name`` unless ``value >= minimum``."""
    if not value >= minimum:
        raise ValueError(f"{name} must be >= {minimum}, got {value}")


def region_median(depth_m: np.ndarray | None, mask: np.ndarray) -> float | None:
    """Median of ``depth_m`` [m] over the True pixels of ``mask``; None without depth or pixels."""
    if depth_m is None or not mask.any():
        return None
    return float(np.median(depth_m[mask]))


def box_median(depth_m: np.ndarray | None, box: tuple[int, int, int, int]) -> float | None:
    """Median of ``depth_m`` [m] inside ``box`` ``(x, y, w, h)`` [px]; None without depth."""
    if depth_m is None:
        return None
    x, y, w, h = box
    patch = depth_m[y : y + h, x : x + w]
    return float(np.median(patch)) if patch.size else None


def components(binary: np.ndarray, connectivity: int = 8) -> tuple[int, np.ndarray, np.ndarray]:
    """OpenCV connected components of the non-zero pixels: ``(count incl. background, labels, stats)``."""
    if connectivity not in CONNECTIVITIES:
        raise ValueError(f"connectivity must be one of {CONNECTIVITIES}, got {connectivity}")
    mask = (np.asarray(binary) > 0).astype(np.uint8)
    n, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=connectivity)
    return n, labels, stats


def detect_components(
    binary: np.ndarray,
    depth_m: np.ndarray | None = None,
    min_area: int = 1,
    min_box_area: int = 0,
    connectivity: int = 8,
) -> list[Detection]:
    """One :class:`Detection` per connected region of non-zero pixels of ``binary`` with at least
    ``min_area`` pixels and a bounding box of at least ``min_box_area`` [px]; ``depth_m`` (same shape,
    [m]) adds each region's median depth."""
    check_positive(min_area, "min_area")
    check_positive(min_box_area, "min_box_area")
    depth = check_depth(depth_m, np.shape(binary))
    n, labels, stats = components(binary, connectivity)
    out = []
    for i in range(1, n):
        x, y, w, h, area = (int(v) for v in stats[i])
        if area < min_area or w * h < min_box_area:
            continue
        window = labels[y : y + h, x : x + w] == i
        med = region_median(None if depth is None else depth[y : y + h, x : x + w], window)
        out.append(Detection((x, y, w, h), area, med))
    return out
