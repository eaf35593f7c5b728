"""Detection by active contours (thesis ch. 5.4): the Canny edges (threshold 100) turned into
contours (``cv2.findContours``, outermost only) and a bounding rectangle around each.

The thesis's "active contours" are OpenCV's contour following on the edge map, not snakes: broken
edges give several contours per object (the failure fig. 5.13 shows), which the measured table keeps.
Only outer contours are kept (``RETR_EXTERNAL``): the border of an edge chain has the chain's bounding
box, so the boxes equal :func:`~falter_gym.perception.edges.detect_edges`' except that chains inside a
closed chain are dropped (and ``area`` is the enclosed area, not the chain's pixel count).
"""

from __future__ import annotations

import cv2
import numpy as np

from falter_gym.perception.detection import Detection, box_median, check_depth
from falter_gym.perception.edges import CANNY_THRESHOLD, DEFAULT_MIN_BOX_AREA, canny_edges


def detect_contours(
    image: np.ndarray,
    threshold: float = CANNY_THRESHOLD,
    min_box_area: int = DEFAULT_MIN_BOX_AREA,
    depth_m: np.ndarray | None = None,
) -> list[Detection]:
    """Bounding rectangles of the outer contours of :func:`~falter_gym.perception.edges.canny_edges`
    with at least ``min_box_area`` [px]; ``area`` is the contour's enclosed area [px] (0 for an open
    chain), ``depth_m`` [m] adds the median depth inside the rectangle."""
    edges = canny_edges(image, threshold)
    depth = check_depth(depth_m, edges.shape)
    contours, _ = cv2.findContours(edges, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    out = []
    for c in contours:
        x, y, w, h = (int(v) for v in cv2.boundingRect(c))
        if w * h < min_box_area:
            continue
        out.append(Detection((x, y, w, h), int(round(cv2.contourArea(c))), box_median(depth, (x, y, w, h))))
    out.sort(key=lambda d: (d.box[1], d.box[0]))
    return out
