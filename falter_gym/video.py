"""MP4 output of rendered episodes."""

from __future__ import annotations

import os
from pathlib import Path

import cv2
import numpy as np


class VideoWriter:
    """MP4 from RGB frames with OpenCV, written atomically (temporary file, then rename on close)."""

    def __init__(self, path: str, fps: int) -> None:
        if not path.endswith(".mp4"):
            raise ValueError(f"--video {path!r}: only .mp4 is supported")
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.tmp = self.path.with_name(f".{self.path.stem}.tmp.mp4")
        self.fps = fps
        self.writer: cv2.VideoWriter | None = None

    def add(self, frame: np.ndarray) -> None:
        if self.writer is None:
            h, w = frame.shape[:2]
            self.writer = cv2.VideoWriter(str(self.tmp), cv2.VideoWriter_fourcc(*"mp4v"), self.fps, (w, h))
        self.writer.write(np.ascontiguousarray(frame[..., ::-1]))

    def close(self) -> None:
        if self.writer is not None:
            self.writer.release()
            os.replace(self.tmp, self.path)
