"""Output of the thesis figures: :class:`FigureResult` and deterministic PNGs.

Every figure function returns a :class:`FigureResult` holding the numbers it plotted (so determinism can
be tested on the data) and writes one PNG. PNGs are drawn on matplotlib's Agg canvas with the default
style and no software/date metadata, so the same data gives the same bytes on the same matplotlib.
"""

from __future__ import annotations

import hashlib
import io
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import matplotlib
import numpy as np
from matplotlib.figure import Figure

from falter_gym.config import atomic_write_bytes

matplotlib.use("Agg")

FIGURE_DPI = 100
"""Resolution of every PNG [dots per inch]."""
PNG_METADATA: dict[str, str | None] = {"Software": None}
"""PNG text chunks: none that vary between runs (matplotlib writes no date into PNGs)."""


@dataclass
class FigureResult:
    """What one figure function produced.

    Attributes:
        name: registry name, e.g. ``"fig8_4_dead_reckoning"``.
        path: the PNG written.
        data: the plotted numbers (arrays and scalars), the basis of the determinism tests.
        summary: one or more lines of numbers worth printing (e.g. the fig. 8.4 error growth).
    """

    name: str
    path: Path
    data: dict[str, Any] = field(default_factory=dict)
    summary: str = ""

    def digest(self) -> str:
        """SHA-256 over the plotted data, keys sorted: equal digests = equal plotted numbers."""
        h = hashlib.sha256()
        for key in sorted(self.data):
            h.update(key.encode())
            value = self.data[key]
            arr = np.ascontiguousarray(np.asarray(value))
            h.update(str(arr.dtype).encode() + str(arr.shape).encode())
            h.update(arr.tobytes() if arr.dtype != object else repr(value).encode())
        return h.hexdigest()


def new_figure(width_in: float, height_in: float) -> Figure:
    """A matplotlib figure on the Agg canvas, independent of pyplot's global state [inches]."""
    with matplotlib.rc_context(matplotlib.rcParamsDefault):
        return Figure(figsize=(width_in, height_in), dpi=FIGURE_DPI, layout="constrained")


def save_figure(fig: Figure, path: Path) -> Path:
    """Render ``fig`` to PNG bytes without varying metadata and write them atomically; returns ``path``."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=FIGURE_DPI, metadata=PNG_METADATA)
    atomic_write_bytes(path, buf.getvalue())
    return path
