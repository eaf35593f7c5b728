"""Object detection with Haar-like feature cascades (thesis ch. 5.2, Viola & Jones 2001).

No cascade is trained here: as in the thesis, only OpenCV's bundled cascades are available, and they
all detect human features (faces, eyes, bodies, number plates). The default is
``haarcascade_fullbody.xml``: of the bundled ones it is the only whole-object detector of an upright,
person-sized silhouette (14 x 28 px window), the closest to the pillars, boxes and tables the copter
meets; a face cascade would need textures the worlds never show. Expect it to score poorly on
obstacles — that is the thesis's point (ch. 5.6). Needs OpenCV 4.x: OpenCV 5 dropped
``CascadeClassifier`` and the bundled cascades (see setup.py).
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import cv2
import numpy as np

from falter_gym.perception.detection import Detection, box_median, check_depth, check_positive, to_gray

#: Bundled cascade used by default (file name in ``cv2.data.haarcascades``).
DEFAULT_CASCADE = "haarcascade_fullbody.xml"
#: Scale step between detection passes (OpenCV's default).
DEFAULT_SCALE_FACTOR = 1.1
#: Overlapping raw detections needed to keep a grouped one (OpenCV's default).
DEFAULT_MIN_NEIGHBORS = 3


def bundled_cascades() -> list[str]:
    """File names of the cascades bundled with the installed OpenCV."""
    return sorted(p.name for p in Path(cv2.data.haarcascades).glob("*.xml"))


@lru_cache(maxsize=8)
def load_cascade(cascade: str = DEFAULT_CASCADE) -> cv2.CascadeClassifier:
    """A ``cv2.CascadeClassifier`` from a bundled file name or a path to a cascade XML."""
    path = Path(cascade)
    if not path.is_file():
        path = Path(cv2.data.haarcascades) / cascade
    if not path.is_file():
        raise ValueError(f"cascade {cascade!r}: no such file; bundled cascades: {', '.join(bundled_cascades())}")
    classifier = cv2.CascadeClassifier(str(path))
    if classifier.empty():
        raise ValueError(f"cascade {cascade!r}: {path} is not a valid OpenCV cascade XML")
    return classifier


def detect_haar(
    image: np.ndarray,
    cascade: str = DEFAULT_CASCADE,
    scale_factor: float = DEFAULT_SCALE_FACTOR,
    min_neighbors: int = DEFAULT_MIN_NEIGHBORS,
    depth_m: np.ndarray | None = None,
) -> list[Detection]:
    """Windows of a gray or RGB uint8 image that ``cascade`` accepts, grouped (``min_neighbors``),
    scanned at every scale ``scale_factor`` (> 1) apart from the cascade's window size up; ``area`` is
    the box area [px], ``depth_m`` [m] adds the median depth inside the box."""
    if not scale_factor > 1.0:
        raise ValueError(f"scale_factor must be > 1, got {scale_factor}")
    check_positive(min_neighbors, "min_neighbors")
    gray = to_gray(image)
    depth = check_depth(depth_m, gray.shape)
    found = load_cascade(cascade).detectMultiScale(gray, scaleFactor=scale_factor, minNeighbors=int(min_neighbors))
    boxes = sorted(tuple(int(v) for v in b) for b in np.reshape(found, (-1, 4)))
    return [Detection((x, y, w, h), w * h, box_median(depth, (x, y, w, h))) for x, y, w, h in boxes]
