"""Shared machinery of the thesis figures: results, deterministic PNG output, scripted simulator scenes.

Every figure function returns a :class:`FigureResult` holding the numbers it plotted (so determinism can
be tested on the data) and writes one PNG. PNGs are drawn on matplotlib's Agg canvas with the default
style and no software/date metadata, so the same data gives the same bytes on the same matplotlib.
"""

from __future__ import annotations

import hashlib
import io
import math
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import matplotlib
import numpy as np
from matplotlib.figure import Figure

import falter_gym  # noqa: F401  (registers the environments)
from falter_gym.config import atomic_write_bytes
from falter_gym.envs.falter_env import FalterEnv

matplotlib.use("Agg")

FIGURE_DPI = 100
"""Resolution of every PNG [dots per inch]."""
PNG_METADATA: dict[str, str | None] = {"Software": None}
"""PNG text chunks: none that vary between runs (matplotlib writes no date into PNGs)."""
SCENE_CELL_M = 0.5
"""Cell size of the scripted scenes' text maps [m]."""
CRUISE_HEIGHT_M = 1.5
"""Flight height of the scripted scenes [m] (the env's start height)."""
THESIS_PLANNING_WH = (640, 480)
"""Image size the thesis planned on [px] (ch. 4.2: Kinect depth stream at 640x480)."""
SIM_BEAMS_WH = (64, 48)
"""Beams of the simulated depth sensor, 3072 = 64x48 (ch. 7.1)."""

LAB_ROWS, LAB_COLS = 18, 40
"""Size of the scripted lab's text map [cells] (9 m x 20 m at 0.5 m cells)."""
#: Clutter of the lab: (map character, first row, first column, rows, columns) [cells], row 0 north;
#: boxes (B), pillars (P), a table (T), hanging beams (H) and a low obstacle (L), see TEXT_LEGEND.
LAB_CLUTTER: tuple[tuple[str, int, int, int, int], ...] = (
    ("S", 9, 2, 1, 1),
    ("G", 9, 37, 1, 1),
    ("P", 9, 8, 1, 1),
    ("B", 5, 9, 2, 2),
    ("H", 10, 12, 3, 2),
    ("T", 3, 14, 2, 2),
    ("L", 13, 9, 2, 2),
    ("P", 14, 15, 1, 1),
    ("B", 12, 20, 2, 3),
    ("P", 5, 22, 1, 1),
    ("H", 7, 27, 3, 2),
    ("B", 10, 31, 2, 2),
)


def lab_map() -> str:
    """The scripted lab as a text map (walls around, :data:`LAB_CLUTTER` inside)."""
    grid = np.full((LAB_ROWS, LAB_COLS), ".", dtype="<U1")
    grid[[0, -1], :] = "#"
    grid[:, [0, -1]] = "#"
    for ch, r, c, nr, nc in LAB_CLUTTER:
        grid[r : r + nr, c : c + nc] = ch
    return "\n".join("".join(row) for row in grid)


LAB_MAP = lab_map()
"""The lab's text map (see :func:`lab_map`)."""


def cell_xy(row: int, col: int, n_rows: int = LAB_ROWS) -> tuple[float, float]:
    """World ``(x, y)`` [m] of the centre of text-map cell ``(row, col)`` (row 0 = north edge)."""
    return (col + 0.5) * SCENE_CELL_M, (n_rows - 1 - row + 0.5) * SCENE_CELL_M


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


@contextmanager
def scene_env(
    map_text: str = LAB_MAP, width: int = SIM_BEAMS_WH[0], height: int = SIM_BEAMS_WH[1]
) -> Iterator[FalterEnv]:
    """A map-scenario env (ray-cast depth at ``width x height`` px), reset with seed 0, closed on exit."""
    env = gym.make(
        "falter_gym/Rooms-v0",
        scenario="map",
        map_text=map_text,
        map_cell_size=SCENE_CELL_M,
        sensor={"width": width, "height": height},
    ).unwrapped
    try:
        env.reset(seed=0)
        yield env
    finally:
        env.close()


@dataclass(frozen=True)
class Pose:
    """A scripted copter pose: position ``(x, y)`` [m] in the world, height ``z`` [m], heading ``yaw`` [deg]."""

    x: float
    y: float
    yaw_deg: float = 0.0
    z: float = CRUISE_HEIGHT_M

    def place(self, env: FalterEnv) -> dict[str, np.ndarray]:
        """Place the copter at this pose at rest; returns the observation (depth and state)."""
        return env.place((self.x, self.y, self.z), math.radians(self.yaw_deg))


def capture(env: FalterEnv, pose: Pose) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
    """Raw z-depth [m] (``inf`` = nothing within 7 m), clamped depth [m] and the observation at ``pose``."""
    obs = pose.place(env)
    return env.sensor.raw().copy(), env.sensor.depth().copy(), obs
