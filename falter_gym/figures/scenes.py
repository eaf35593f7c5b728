"""Scripted simulator scenes of the thesis figures: the lab map, copter poses and depth captures."""

from __future__ import annotations

import math
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass

import gymnasium as gym
import numpy as np

import falter_gym  # noqa: F401  (registers the environments)
from falter_gym.envs.falter_env import FalterEnv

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
LAB_START_CELL, LAB_GOAL_CELL = (9, 2), (9, 37)
"""Start and goal of the lab's route, text-map cells ``(row, col)``."""
#: Clutter of the lab by map character (see TEXT_LEGEND): boxes (B), pillars (P), hanging beams (H),
#: a table (T) and a low obstacle (L), each ``(first row, first column, rows, columns)`` [cells], row 0 north.
LAB_CLUTTER: dict[str, tuple[tuple[int, int, int, int], ...]] = {
    "P": ((9, 8, 1, 1), (14, 15, 1, 1), (5, 22, 1, 1)),
    "B": ((5, 9, 2, 2), (12, 20, 2, 3), (10, 31, 2, 2)),
    "H": ((10, 12, 3, 2), (7, 27, 3, 2)),
    "T": ((3, 14, 2, 2),),
    "L": ((13, 9, 2, 2),),
}


def lab_map() -> str:
    """The scripted lab as a text map (walls around, :data:`LAB_CLUTTER` inside)."""
    grid = np.full((LAB_ROWS, LAB_COLS), ".", dtype="<U1")
    grid[[0, -1], :] = "#"
    grid[:, [0, -1]] = "#"
    for ch, rects in LAB_CLUTTER.items():
        for r, c, nr, nc in rects:
            grid[r : r + nr, c : c + nc] = ch
    grid[LAB_START_CELL], grid[LAB_GOAL_CELL] = "S", "G"
    return "\n".join("".join(row) for row in grid)


LAB_MAP = lab_map()
"""The lab's text map (see :func:`lab_map`)."""


def cell_xy(row: int, col: int, n_rows: int = LAB_ROWS) -> tuple[float, float]:
    """World ``(x, y)`` [m] of the centre of text-map cell ``(row, col)`` (row 0 = north edge)."""
    return (col + 0.5) * SCENE_CELL_M, (n_rows - 1 - row + 0.5) * SCENE_CELL_M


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
