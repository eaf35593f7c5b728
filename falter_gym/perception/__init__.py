"""Obstacle detection on the Kinect's RGB and depth images (thesis ch. 5): one module per technique,
each a pure function ``detect_*(image, ...) -> list[Detection]``, and their benchmark against the
simulator's ground truth (:mod:`falter_gym.perception.bench`, ``falter perception-bench``)."""

from falter_gym.perception.blobs import Blob, detect_blobs, detect_depth_blobs, remove_small_blobs
from falter_gym.perception.colour import TRACKED_RED, HsvRange, detect_colour
from falter_gym.perception.contours import detect_contours
from falter_gym.perception.detection import Detection
from falter_gym.perception.edges import canny_edges, detect_edges
from falter_gym.perception.haar import detect_haar

__all__ = [
    "TRACKED_RED",
    "Blob",
    "Detection",
    "HsvRange",
    "canny_edges",
    "detect_blobs",
    "detect_colour",
    "detect_contours",
    "detect_depth_blobs",
    "detect_edges",
    "detect_haar",
    "remove_small_blobs",
]
