"""Obstacle detection on the Kinect's depth (and RGB) images (thesis ch. 5)."""

from falter_gym.perception.blobs import Blob, detect_blobs, remove_small_blobs

__all__ = ["Blob", "detect_blobs", "remove_small_blobs"]
