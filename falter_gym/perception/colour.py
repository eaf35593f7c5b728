"""Colour detection (thesis ch. 5.1): threshold the HSV image between a lower and an upper bound,
then take the connected regions of the kept pixels.

OpenCV's 8-bit HSV: hue in [0, 180) (degrees / 2), saturation and value in [0, 255]. A range whose
lower hue exceeds its upper hue wraps around 0 (red). The thesis tracked blue (fig. 5.2) and prints
no numbers; our worlds' tracked colour is the first of ``generation.OBSTACLE_COLORS`` (red), so the
default range is red's.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from falter_gym.perception.detection import Detection, check_image, detect_components

#: OpenCV's 8-bit hue period (hue [deg] / 2).
HUE_PERIOD = 180
#: Largest 8-bit saturation / value.
CHANNEL_MAX = 255


@dataclass(frozen=True)
class HsvRange:
    """Inclusive OpenCV HSV bounds ``(h, s, v)``; hue wraps when ``lower[0] > upper[0]``."""

    lower: tuple[int, int, int]
    upper: tuple[int, int, int]

    def __post_init__(self) -> None:
        for name, bound in (("lower", self.lower), ("upper", self.upper)):
            h, s, v = bound
            if not (0 <= h < HUE_PERIOD and 0 <= s <= CHANNEL_MAX and 0 <= v <= CHANNEL_MAX):
                raise ValueError(
                    f"HsvRange.{name} {bound}: hue must be in [0, {HUE_PERIOD}), saturation and value in "
                    f"[0, {CHANNEL_MAX}]"
                )
        if self.lower[1] > self.upper[1] or self.lower[2] > self.upper[2]:
            raise ValueError(f"HsvRange: lower saturation/value {self.lower} above upper {self.upper}")

    def mask(self, hsv: np.ndarray) -> np.ndarray:
        """uint8 0/255 mask of the pixels of an OpenCV HSV image inside the range."""
        (h0, s0, v0), (h1, s1, v1) = self.lower, self.upper
        if h0 <= h1:
            return cv2.inRange(hsv, (h0, s0, v0), (h1, s1, v1))
        return cv2.inRange(hsv, (h0, s0, v0), (HUE_PERIOD - 1, s1, v1)) | cv2.inRange(hsv, (0, s0, v0), (h1, s1, v1))


#: The tracked red (RGB 0.9, 0.1, 0.1 = hue 0): +/- 8 hue steps (16 deg; the brown 0.55, 0.35, 0.2 is at 13), saturated (> 100) and not dark
#: (> 50), which keeps shaded faces of a red obstacle and rejects the grey walls, floor and the brown.
TRACKED_RED = HsvRange((172, 100, 50), (8, 255, 255))
#: Smallest colour region [px] kept (specks along anti-aliased edges are smaller).
DEFAULT_MIN_COLOUR_AREA = 80


def colour_mask(rgb: np.ndarray, hsv_range: HsvRange = TRACKED_RED) -> np.ndarray:
    """uint8 0/255 mask of the pixels of an RGB ``(H, W, 3)`` uint8 image inside ``hsv_range``."""
    arr = check_image(rgb, "rgb", channels=(3,))
    return hsv_range.mask(cv2.cvtColor(arr, cv2.COLOR_RGB2HSV))


def detect_colour(
    rgb: np.ndarray,
    hsv_range: HsvRange = TRACKED_RED,
    min_area: int = DEFAULT_MIN_COLOUR_AREA,
    depth_m: np.ndarray | None = None,
) -> list[Detection]:
    """Regions of the RGB image inside ``hsv_range`` with at least ``min_area`` [px] (ch. 5.1);
    ``depth_m`` [m] (same ``(H, W)``) adds their median depth."""
    return detect_components(colour_mask(rgb, hsv_range), depth_m, min_area=min_area)
