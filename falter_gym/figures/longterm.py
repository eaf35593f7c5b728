"""Figures of the long-term planner (thesis ch. 8): the imaginary 640x480 px = 50 m x 50 m floor map and
its initial 2D A* route from pixel (320, 10) to (450, 410) (fig. 8.2, 8.3), and the dead-reckoning
localisation of eq. 8.1 at 1.5 m/s and 0.5 s sampling against the true path (fig. 8.4).

Map frame (fig. 8.1): pixel ``(x, y)`` = (column, row), origin at the top-left corner, y down; metres
follow the thesis's mapping function per axis, so one pixel is 50/640 m wide and 50/480 m high.

Fig. 8.4 compares three velocity sources for eq. 8.1 along the same true flight (constant 1.5 m/s along
the route, sampled every 0.5 s): the exact velocity (error ~0: eq. 8.1 with zero acceleration is exact
for piecewise-constant velocity), a noisy velocity (white noise, an assumed model: the error is a random
walk growing like sqrt(t), the thesis's "additive error"), and the thesis's own velocity vectors, 1.5 m/s
"in one or both directions" taken from the shape of the path (a systematic error growing with t).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes

from falter_gym.envs.vehicle import load_vehicle
from falter_gym.figures.output import FigureResult, new_figure, save_figure
from falter_gym.planning import astar, dead_reckon_track, inflate

THESIS_MAP_PX = (640, 480)
"""Imaginary floor map of fig. 8.2, ``(width, height)`` [px] (ch. 8)."""
THESIS_MAP_M = (50.0, 50.0)
"""Real size the map stands for, ``(width, height)`` [m] (ch. 8)."""
THESIS_START_PX = (320, 10)
"""Start of the initial path, pixel ``(x, y)`` [px] (ch. 8)."""
THESIS_GOAL_PX = (450, 410)
"""Target of the initial path, pixel ``(x, y)`` [px] (ch. 8)."""
THESIS_SPEED_MPS = 1.5
"""Constant speed of the copter along the initial path [m/s] (ch. 8)."""
THESIS_SAMPLE_S = 0.5
"""Sampling time of the dead reckoning, eq. 8.1 [s] (ch. 8)."""
WALL_PX = 3
"""Thickness of the imaginary map's walls [px]."""
#: Interior walls of the imaginary map, ``(x0, y0, x1, y1)`` inclusive [px]; gaps in them are doors.
FLOOR_MAP_WALLS: tuple[tuple[int, int, int, int], ...] = (
    (0, 120, 259, 122),  # corridor wall north, west part (door 260-309)
    (310, 120, 639, 122),  # corridor wall north, east part
    (0, 200, 419, 202),  # corridor wall south, west part (door 420-469)
    (470, 200, 639, 202),  # corridor wall south, east part
    (200, 0, 202, 119),  # between the two northern rooms
    (300, 203, 302, 479),  # between the southern rooms, west
    (302, 330, 519, 332),  # southern hall divider (door 520-569)
    (570, 330, 639, 332),
    (520, 203, 522, 280),  # a partition inside the south-east room
)
VELOCITY_NOISE_STD_MPS = 0.15
"""Std of the white noise on each measured velocity component [m/s] (10 % of 1.5 m/s; assumed, the
thesis gives no noise model)."""
DRIFT_SEEDS = 20
"""Noisy dead-reckoning runs averaged in fig. 8.4's error statistics."""
N_QUARTERS = 4
"""Fig. 8.4's error is summarised per quarter of the flight."""


def map_range(x: np.ndarray | float, in_min: float, in_max: float, out_min: float, out_max: float) -> np.ndarray:
    """The thesis's mapping function (ch. 8): ``(x - in_min) (out_max - out_min) / (in_max - in_min) + out_min``."""
    if in_max == in_min:
        raise ValueError(f"map_range: empty input range [{in_min}, {in_max}]")
    return (np.asarray(x, dtype=float) - in_min) * (out_max - out_min) / (in_max - in_min) + out_min


def px_to_metres(px_xy: np.ndarray) -> np.ndarray:
    """``(N, 2)`` map pixels ``(x, y)`` [px] -> map-frame metres ``(X, Y)`` [m], per axis (fig. 8.1)."""
    p = np.asarray(px_xy, dtype=float).reshape(-1, 2)
    (w, h), (wm, hm) = THESIS_MAP_PX, THESIS_MAP_M
    return np.column_stack([map_range(p[:, 0], 0, w, 0, wm), map_range(p[:, 1], 0, h, 0, hm)])


def thesis_floor_map() -> np.ndarray:
    """The imaginary floor map of fig. 8.2: ``(480, 640)`` bool, True = wall; outer walls plus
    :data:`FLOOR_MAP_WALLS` (three rooms north, a corridor, three rooms south, doors between)."""
    w, h = THESIS_MAP_PX
    occ = np.zeros((h, w), dtype=bool)
    occ[:WALL_PX, :] = occ[-WALL_PX:, :] = True
    occ[:, :WALL_PX] = occ[:, -WALL_PX:] = True
    for x0, y0, x1, y1 in FLOOR_MAP_WALLS:
        occ[y0 : y1 + 1, x0 : x1 + 1] = True
    return occ


@dataclass(frozen=True)
class Route:
    """The initial path of fig. 8.3: A* cells ``(row, col)``, the same as pixels ``(x, y)`` [px] and metres."""

    occupancy: np.ndarray
    inflated: np.ndarray
    path_px: np.ndarray
    path_m: np.ndarray

    @property
    def length_m(self) -> float:
        """Length of the route [m]."""
        return float(np.linalg.norm(np.diff(self.path_m, axis=0), axis=1).sum())


def long_term_route() -> Route:
    """Plan fig. 8.3's initial path with :func:`falter_gym.planning.astar` on the floor map, walls inflated
    by the L3-ME's guard radius (in pixels of the finer axis, so at least that clearance on both axes)."""
    occ = thesis_floor_map()
    metres_per_px = min(THESIS_MAP_M[0] / THESIS_MAP_PX[0], THESIS_MAP_M[1] / THESIS_MAP_PX[1])
    grown = inflate(occ, load_vehicle("l3me").guard_radius / metres_per_px)
    (sx, sy), (gx, gy) = THESIS_START_PX, THESIS_GOAL_PX
    cells = astar(grown, (sy, sx), (gy, gx))
    if cells is None:
        raise RuntimeError("no route on the imaginary floor map; FLOOR_MAP_WALLS closed every door")
    path_px = np.asarray(cells, dtype=float)[:, ::-1]
    return Route(occ, grown, path_px, px_to_metres(path_px))


def true_track(path_m: np.ndarray, speed: float = THESIS_SPEED_MPS, dt: float = THESIS_SAMPLE_S) -> np.ndarray:
    """Positions ``(N + 1, 2)`` [m] of a flight at constant ``speed`` [m/s] along ``path_m``, every ``dt`` [s],
    ending exactly at the path's end (the last interval may be shorter)."""
    if speed <= 0 or dt <= 0:
        raise ValueError(f"speed and dt must be positive, got {speed} m/s, {dt} s")
    seg = np.linalg.norm(np.diff(path_m, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    samples = np.append(np.arange(0.0, s[-1], speed * dt), s[-1])
    return np.column_stack([np.interp(samples, s, path_m[:, 0]), np.interp(samples, s, path_m[:, 1])])


def thesis_velocities(track_m: np.ndarray, speed: float = THESIS_SPEED_MPS, dt: float = THESIS_SAMPLE_S) -> np.ndarray:
    """The thesis's velocity vectors (ch. 8): ``speed`` [m/s] "in one or both directions" by the path's shape,
    i.e. each component ``+-speed`` or 0 after rounding the heading of every interval to 8 directions."""
    step = np.diff(track_m, axis=0)
    heading = np.arctan2(step[:, 1], step[:, 0])
    octant = np.round(heading / (np.pi / 4.0)) * (np.pi / 4.0)
    return speed * np.column_stack([np.round(np.cos(octant)), np.round(np.sin(octant))])


@dataclass(frozen=True)
class Drift:
    """Fig. 8.4's dead-reckoning runs along one true track.

    Attributes:
        times_s: ``(N + 1,)`` sample times [s].
        true_m: ``(N + 1, 2)`` true positions [m].
        exact_m: ``(N + 1, 2)`` eq. 8.1 with the exact velocities [m].
        noisy_m: ``(S, N + 1, 2)`` eq. 8.1 with noisy velocities, one run per seed [m].
        thesis_m: ``(N + 1, 2)`` eq. 8.1 with the thesis's 8-direction 1.5 m/s velocity vectors [m].
    """

    times_s: np.ndarray
    true_m: np.ndarray
    exact_m: np.ndarray
    noisy_m: np.ndarray
    thesis_m: np.ndarray

    def error(self, estimate: np.ndarray) -> np.ndarray:
        """Euclidean position error ``|estimate - true|`` [m], for ``(N + 1, 2)`` or ``(S, N + 1, 2)``."""
        return np.linalg.norm(estimate - self.true_m, axis=-1)

    def quarter_rms(self, estimate: np.ndarray) -> np.ndarray:
        """RMS error [m] in each quarter of the flight (the start sample excluded), ``(..., 4)``."""
        err = self.error(estimate)[..., 1:]
        parts = np.array_split(np.arange(err.shape[-1]), N_QUARTERS)
        return np.stack([np.sqrt(np.mean(err[..., idx] ** 2, axis=-1)) for idx in parts], axis=-1)


def dead_reckoning_drift(
    track_m: np.ndarray,
    seed: int = 0,
    n_seeds: int = DRIFT_SEEDS,
    noise_std: float = VELOCITY_NOISE_STD_MPS,
    dt: float = THESIS_SAMPLE_S,
) -> Drift:
    """Integrate eq. 8.1 (zero acceleration, sampling ``dt`` [s]) along ``track_m`` with exact, noisy and the
    thesis's velocities; the noisy runs use seeds ``seed .. seed + n_seeds - 1`` (``noise_std`` [m/s])."""
    track = np.asarray(track_m, dtype=float)
    if track.ndim != 2 or track.shape[1] != 2 or len(track) < 2:
        raise ValueError(f"track must be (N + 1, 2) with N >= 1, got shape {track.shape}")
    if n_seeds < 1 or noise_std < 0:
        raise ValueError(f"need n_seeds >= 1 and noise_std >= 0, got {n_seeds}, {noise_std}")
    v_true = np.diff(track, axis=0) / dt
    noisy = np.stack(
        [
            dead_reckon_track(track[0], v_true + np.random.default_rng(s).normal(0.0, noise_std, v_true.shape), dt)
            for s in range(seed, seed + n_seeds)
        ]
    )
    return Drift(
        times_s=dt * np.arange(len(track)),
        true_m=track,
        exact_m=dead_reckon_track(track[0], v_true, dt),
        noisy_m=noisy,
        thesis_m=dead_reckon_track(track[0], thesis_velocities(track), dt),
    )


def _draw_map(ax: Axes, route: Route, title: str, with_path: bool) -> None:
    """The floor map (walls black) in metres, start and goal, optionally the route."""
    extent = (0.0, THESIS_MAP_M[0], THESIS_MAP_M[1], 0.0)
    ax.imshow(~route.occupancy, cmap="gray", vmin=0, vmax=1, extent=extent, aspect="equal")
    if with_path:
        ax.plot(route.path_m[:, 0], route.path_m[:, 1], "r-", lw=1.5, label=f"A* route, {route.length_m:.1f} m")
    start, goal = px_to_metres(np.array([THESIS_START_PX, THESIS_GOAL_PX]))
    ax.plot(*start, "go", ms=8, label=f"start px {THESIS_START_PX}")
    ax.plot(*goal, "b*", ms=12, label=f"goal px {THESIS_GOAL_PX}")
    ax.set_xlabel("X [m]")
    ax.set_ylabel("Y [m] (down, map frame of fig. 8.1)")
    ax.set_title(title)
    ax.legend(fontsize=7, loc="lower left")


def fig8_2_8_3_floor_map(out_dir: Path, seed: int = 0) -> FigureResult:
    """Fig. 8.2/8.3: the imaginary 640x480 px = 50x50 m floor map and the initial A* path on it."""
    route = long_term_route()
    fig = new_figure(11.0, 5.0)
    ax_map, ax_path = fig.subplots(1, 2)
    _draw_map(ax_map, route, "fig. 8.2: imaginary map, 640x480 px = 50x50 m", with_path=False)
    _draw_map(ax_path, route, "fig. 8.3: initial path (2D A*)", with_path=True)
    path = save_figure(fig, out_dir / "fig8_2_8_3_floor_map.png")
    return FigureResult(
        "fig8_2_8_3_floor_map",
        path,
        {"occupancy": route.occupancy, "path_px": route.path_px, "path_m": route.path_m},
        f"route of {len(route.path_px)} cells, {route.length_m:.2f} m",
    )


def drift_summary(drift: Drift) -> str:
    """Fig. 8.4's numbers: final and per-quarter RMS errors of each velocity source."""
    noisy_q = drift.quarter_rms(drift.noisy_m).mean(axis=0)
    thesis_q = drift.quarter_rms(drift.thesis_m)
    t_end = drift.times_s[-1]
    lines = [
        f"dead reckoning over {t_end:.1f} s ({len(drift.times_s) - 1} samples of {THESIS_SAMPLE_S} s at "
        f"{THESIS_SPEED_MPS} m/s):",
        f"  exact velocity: max error {drift.error(drift.exact_m).max():.2e} m",
        f"  noisy velocity (std {VELOCITY_NOISE_STD_MPS} m/s, {drift.noisy_m.shape[0]} seeds): final error "
        f"{drift.error(drift.noisy_m)[:, -1].mean():.2f} m mean; RMS per quarter "
        + " < ".join(f"{q:.2f}" for q in noisy_q)
        + " m",
        f"  thesis velocity vectors (8 directions, 1.5 m/s per axis): final error "
        f"{drift.error(drift.thesis_m)[-1]:.2f} m; RMS per quarter " + ", ".join(f"{q:.2f}" for q in thesis_q) + " m",
    ]
    return "\n".join(lines)


def fig8_4_dead_reckoning(out_dir: Path, seed: int = 0) -> FigureResult:
    """Fig. 8.4: eq. 8.1 localisation against the true path, and the error growth over time."""
    route = long_term_route()
    drift = dead_reckoning_drift(true_track(route.path_m), seed=seed)
    fig = new_figure(12.0, 5.0)
    ax_p, ax_e = fig.subplots(1, 2)
    _draw_map(ax_p, route, "fig. 8.4: localisation by eq. 8.1", with_path=False)
    ax_p.plot(drift.true_m[:, 0], drift.true_m[:, 1], "k-", lw=2, label="true path")
    ax_p.plot(drift.exact_m[:, 0], drift.exact_m[:, 1], "c--", lw=1, label="exact velocity")
    ax_p.plot(drift.noisy_m[0, :, 0], drift.noisy_m[0, :, 1], "m-", lw=1, label="noisy velocity (one seed)")
    ax_p.plot(drift.thesis_m[:, 0], drift.thesis_m[:, 1], "r-", lw=1, label="thesis velocity vectors")
    ax_p.legend(fontsize=7, loc="lower left")
    noisy_err = drift.error(drift.noisy_m)
    ax_e.fill_between(
        drift.times_s, noisy_err.min(axis=0), noisy_err.max(axis=0), color="m", alpha=0.2, label="noisy: range"
    )
    ax_e.plot(drift.times_s, noisy_err.mean(axis=0), "m-", label=f"noisy: mean of {noisy_err.shape[0]} seeds")
    ax_e.plot(drift.times_s, drift.error(drift.thesis_m), "r-", label="thesis velocity vectors")
    ax_e.plot(drift.times_s, drift.error(drift.exact_m), "c--", label="exact velocity")
    ax_e.set_xlabel("time [s]")
    ax_e.set_ylabel("position error [m]")
    ax_e.set_title("additive error of dead reckoning")
    ax_e.grid(True, lw=0.3)
    ax_e.legend(fontsize=7)
    path = save_figure(fig, out_dir / "fig8_4_dead_reckoning.png")
    return FigureResult(
        "fig8_4_dead_reckoning",
        path,
        {
            "times_s": drift.times_s,
            "true_m": drift.true_m,
            "exact_m": drift.exact_m,
            "noisy_m": drift.noisy_m,
            "thesis_m": drift.thesis_m,
            "noisy_quarter_rms_m": drift.quarter_rms(drift.noisy_m).mean(axis=0),
            "thesis_quarter_rms_m": drift.quarter_rms(drift.thesis_m),
        },
        drift_summary(drift),
    )
