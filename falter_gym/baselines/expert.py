"""The FALTER expert: the thesis's situational planner (ch. 6) on the long-term route (ch. 8), run as a
policy with stable-baselines3's ``predict`` signature so one evaluation path scores expert and agents.

Per frame (:meth:`FalterExpert.plan`): depth (uint8) -> metres -> binary depth image -> small blobs
removed -> spiral search for a free copter rectangle, started where the route waypoint projects into the
image -> Kalman-smoothed target -> 3D A* over copter-sized nodes -> cubic interpolation -> velocity and
yaw-rate set-points along the path. Where the thesis was myopic, the expert yaws toward its target,
relaxes the 3 m free-space requirement step by step (flying slower) before it gives up, and when no
free rectangle exists at all it brakes and turns toward the more open side instead of flying blind.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import cv2
import numpy as np

from falter_gym.baselines.kernels import (
    band_window,
    map_frame_points,
    mark_band_rays,
    mark_in_cone,
    mark_points_seen,
    nearest_free,
    rays_meet_known,
    tube_first_hit,
)
from falter_gym.config import build, load_preset, param
from falter_gym.envs import gridsearch
from falter_gym.envs.route import Route
from falter_gym.envs.sensor import depth_to_metres
from falter_gym.perception import remove_small_blobs
from falter_gym.planning import (
    KalmanState,
    binary_depth,
    camera_to_pixel,
    cubic_interpolate,
    filter_step,
    find_safe_area,
    inflate,
    pixel_to_camera,
    plan_path_3d,
)
from falter_gym.planning.obstacle_map import ObstacleMap, odometry_step, rotate_z

# Indices of the env's state vector (falter_gym.envs.falter_env.STATE_FIELDS).
_WP, _GOAL, _VEL, _HEIGHT, _YAW_SIN, _YAW_COS, _ROLL, _PITCH = slice(0, 3), slice(3, 6), slice(6, 9), 10, 11, 12, 13, 14


@dataclass(frozen=True)
class ExpertConfig:
    """Parameters of the FALTER expert (``configs/expert/*.yaml``)."""

    planner: str = param(
        "mapping",
        "situational: the thesis's per-frame pipeline only; mapping: plus a 2.5D obstacle memory and A*",
        choices=("mapping", "situational"),
    )
    use_compass: bool = param(True, "heading from the state's compass entries (else dead-reckoned yaw rate)")
    use_floor_map: bool = param(
        True, "start each episode's memory with the walls of the known floor map (DESIGN.md: walls and doors)"
    )
    map_resolution: float = param(0.1, "obstacle memory cell [m]", low=0.02, high=0.5)
    map_extent: float = param(64.0, "obstacle memory side length, centred on the start [m]", low=4.0)
    band_centres: tuple[float, ...] = param((1.5, 0.7, 2.3), "flight heights planned for, nominal first [m]", low=0.2)
    band_half: float = param(0.25, "obstacle points within this height of a band block it [m]", low=0.05)
    map_min_hits: int = param(2, "points per cell before it counts as occupied", low=1)
    map_skip_near: bool = param(
        True, "leave pixels at the minimum depth whose ray meets a known wall before it out of the memory"
    )
    near_fill: float | None = param(
        None,
        "a pixel at the minimum depth (an obstacle nearer than that) also maps a point at this z-depth [m] "
        "along its ray, unless the ray meets a known wall first (None: only the clamped point)",
        low=0.1,
    )
    map_window: float = param(3.5, "half side of the local planning window [m]", low=1.0)
    map_margin: float = param(0.15, "clearance beyond the guard radius in the map planner [m]", low=0.0)
    min_margin: float = param(
        0.07, "the smallest clearance beyond the guard radius tried before a band counts as blocked [m]", low=0.0
    )
    stuck_frames: int = param(
        45, "map-planner frames braking in a row before the copter backs off along its own trail", low=1
    )
    squeeze_margin: float | None = param(
        None,
        "a last resort: the clearance beyond the guard radius [m] also tried once the map planner has found no "
        "path for squeeze_after frames (retreats included), until it flies with a normal margin again "
        "(None: never; the env's feasibility check needs 0; 0 after 30 frames in the default preset since "
        "session 11: README, expert)",
        low=0.0,
    )
    squeeze_after: int = param(90, "frames without a map path before squeeze_margin is tried", low=1)
    observed_after: int | None = param(
        None, "frames without a map path before observed_height_change is dropped (None: squeeze_after)", low=1
    )
    stuck_progress: float | None = param(
        None,
        "the count of braking frames (stuck_frames) starts afresh only once the copter has flown this far from "
        "where it first flew again [m]; a frame or two of flight in between does not clear it (None: the "
        "first frame it flies clears it)",
        low=0.0,
    )
    reroute_stalls: int | None = param(
        None,
        "stalls (stuck_frames braking in a row) after which the copter plans its own route to the goal over "
        "its memory (the known walls plus the obstacles mapped at cruise height; unobserved space counts as "
        "free) and follows it instead of the env's route, re-planned at every later stall (None: never)",
        low=1,
    )
    backtrack_distance: float = param(
        1.5, "how far back along its own flown trail (known free space) a stuck copter retreats [m]", low=0.2
    )
    probe_retreats: int = param(
        2,
        "times per episode the copter backs off along its trail to look under/over an obstacle it came too "
        "close to observe the gap of (the target unreachable meanwhile; 0 = never)",
        low=0,
    )
    look_changes: int = param(
        2,
        "times per episode the copter changes height in place into the band of an unobserved gap under/over "
        "the obstacle in its way, to look through it (before backing off to look; 0 = never)",
        low=0,
    )
    look_frames: int = param(30, "frames a height change to look lasts at most", low=1)
    backtrack_speed: float = param(0.3, "speed of the retreat, fraction of max_speed", low=0.05, high=1.0)
    escape_radius: float = param(
        0.4, "a start inside a mapped obstacle's inflation plans out via the nearest free cell this near [m]", low=0.0
    )
    plan_ahead: float = param(3.0, "plan toward a point this far along the waypoint's direction [m]", low=0.5)
    ahead_detour: float | None = param(
        1.0,
        "a map path to the plan-ahead point longer than the waypoint's own path plus the distance between the "
        "two by more than this [m] is dropped for the waypoint's (the point beyond the waypoint may lie behind "
        "a wall the route turns at; None: always the plan-ahead point)",
        low=0.0,
    )
    known_space_only: bool = param(True, "plan only through floor cells the camera has looked through")
    peek_frames: int = param(
        15,
        "with hidden_radius: frames in a row the copter turns in place toward the unobserved cells that "
        "block its path only by that radius, before it flies the path they block only themselves from",
        low=0,
    )
    hidden_radius: float | None = param(
        None,
        "with known_space_only: never-observed cells out of the camera's view cone keep the map path this "
        "far away [m] where they lie beyond the copter's own disc by more than this radius (None: they block "
        "only themselves): the copter's body does not sweep unobserved space beside it",
        low=0.0,
    )
    prefer_reachable_band: bool = param(
        True,
        "change height when the target is blocked at cruise height "
        "(experimental: passes hanging beams, but detours worse)",
    )
    retreat_heights_in_place: bool = param(
        False,
        "a back-off along the trail changes height only in place, where the trail's height changed on the way "
        "(as it was flown: height first, then on), and flies at the height it has up to there (False: it steers "
        "at the height of the trail point 0.4 m ahead, climbing while it leaves from under a hanging obstacle)",
    )
    retreat_into_seen: bool = param(
        False,
        "when the own trail is shorter than a back-off needs (a copter stalled near its start), extend it at its "
        "start straight away from the route waypoint (or up to 90 deg to either side) through observed free "
        "space at cruise height, so that it can still back off to look or to plan afresh (False: no back-off "
        "without a trail: such a copter braked in place until the time ran out)",
    )
    partial_in_current_band: bool = param(
        False,
        "a target out of reach in every band gets a partial path in the copter's current band too when the "
        "nominal band has none (flying over low clutter or under a beam, the copter's own cell closed in the "
        "nominal band: on toward the target at the height it flies; False: the nominal band's only, and the "
        "copter braked, backed off and came back again and again; true in the default preset since session 12)",
    )
    climb_blind: bool = param(
        True,
        "climb in place into a band above even where the camera never saw it at the copter's own cell (it "
        "cannot look straight up) when the memory maps no obstacle of that band within climb_blind_distance",
    )
    climb_blind_distance: float = param(
        1.5,
        "a blind climb needs this clearance [m] from obstacles mapped in the band above (from the front face "
        "of an obstacle it flew under: its far part was never seen)",
        low=0.0,
    )
    observed_height_change: bool = param(
        False,
        "a height change in place needs the copter's whole disc (radius copter_width / 2) observed in the "
        "target band, not only the cell under its centre (an obstacle beside or under it, occluded when it "
        "was seen, stays unobserved); not after observed_after frames without a path; fewer collisions, "
        "more timeouts (session 8; on in the default preset since session 9)",
    )
    band_after_retreat: bool = param(
        False,
        "after backing off along the trail (which follows the trail's heights) the copter's band is the one "
        "nearest its height, so that a height change from there is checked as one (observed disc, start "
        "clear with the full margin); else the band it flew in before",
    )
    unclear_bands_after: int | None = param(
        None,
        "after this many frames in a row without a map path, a band in which the target is reachable is "
        "flown also where the first obstacle across the straight corridor has not been seen absent at its "
        "height (an obstacle passed under or over off the straight line: beside a pillar under a hanging box, "
        "say); the height change still needs the copter's disc clear and observed there (None: never)",
        low=1,
    )
    layered_bands: bool = param(
        False,
        "when the target is out of reach in every band alone, plan across the bands (layered A*): fly in the "
        "current band to a cell where the height may change (the copter's disc clear in every band passed "
        "and observed in each), change height there in place, and fly on in the other band",
    )
    layered_climb_cost: float = param(
        1.0, "cost of one metre of height change in the layered search, in metres of horizontal flight", low=0.0
    )
    vertical_first: bool = param(
        True, "fly over/under an obstacle blocking the straight corridor once the gap there has been observed"
    )
    map_turn_first_deg: float = param(
        25.0, "path bearing beyond which the copter mostly turns first [deg]", low=5.0, high=180.0
    )
    height_tolerance: float = param(0.15, "height error beyond which horizontal motion waits [m]", low=0.02)
    nominal_height_tolerance: float | None = param(
        None,
        "height_tolerance of the mapping planner while its target is the nominal band (band_centres[0]) [m]; "
        "the other bands keep height_tolerance, as a copter flying under a hanging or over a low obstacle has "
        "only band_half above and below its band checked (None: height_tolerance in every band)",
        low=0.02,
    )
    height_slowdown: float | None = param(
        None,
        "height error at which the mapping planner's horizontal motion stops [m]: from the band's tolerance "
        "(height_tolerance, or nominal_height_tolerance in the nominal band) up to it the speed falls linearly "
        "from full to 0 while the height changes; smooth labels for a learner (None: full speed within the "
        "tolerance, a height change in place beyond it)",
        low=0.02,
    )
    base_rect_wh: tuple[int, int] = param((150, 50), "copter rectangle at base_image_wh [px] (ch. 6.1)", low=1)
    base_image_wh: tuple[int, int] = param((640, 480), "image size base_rect_wh refers to [px]", low=1)
    rect_margin: float = param(1.3, "rectangle scale factor beyond the copter's size (1 = thesis)", low=0.5, high=3.0)
    planning_image_wh: tuple[int, int] | None = param(
        None, "upsample the depth image to this size before planning (thesis: 640x480 from 64x48 beams)"
    )
    far_levels: tuple[float, ...] = param(
        (3.0, 2.4, 1.9, 1.5), "free-space depths tried in turn [m]; the thesis uses only 3.0", low=0.95, high=3.0
    )
    min_blob_area: float = param(
        0.002, "obstacle blobs smaller than this fraction of the image are noise and dropped (0 = off)", low=0.0
    )
    kalman_sensor_var: float = param(
        2.0, "Kalman sensor variance Q of the target [px^2 at 64x48] (0 = no filter)", low=0.0
    )
    kalman_process_var: float = param(4.0, "Kalman process variance of the target [px^2 at 64x48 per frame]", low=0.0)
    layer_spacing: float = param(0.35, "3D A* depth layer spacing [m]", low=0.05)
    astar_margin: float = param(0.25, "3D A* depth clearance of a node [m]", low=0.0)
    lookahead: float = param(1.2, "steer toward the path point this far ahead [m]", low=0.5, high=3.0)
    cruise: float = param(1.0, "speed at full free space, fraction of max_speed", low=0.05, high=1.0)
    map_speed_rise: float | None = param(
        None,
        "the mapping planner's horizontal speed command rises by at most this much a frame, fraction of "
        "max_speed (it falls at once; None: no limit): a path that shifts beside a wall does not jump the "
        "command, and the copter's tilt with it",
        low=0.01,
        high=1.0,
    )
    min_speed: float = param(0.3, "speed at the smallest far level, fraction of cruise", low=0.0, high=1.0)
    lateral_fraction: float = param(
        0.25, "share of the path direction flown sideways (the rest by yawing)", low=0.0, high=1.0
    )
    yaw_gain: float = param(2.0, "yaw rate per radian of bearing [1/s]", low=0.0)
    route_weight: float = param(
        0.5, "weight of the route bearing against the target bearing in the yaw command", low=0.0, high=1.0
    )
    turn_in_place_deg: float = param(
        50.0, "waypoint bearing beyond which the expert turns before flying [deg]", low=5.0, high=180.0
    )
    vertical_gain: float = param(1.0, "climb rate per metre of height error toward the path [1/s]", low=0.0)
    min_height: float = param(0.5, "the per-frame pipeline and the brakes hold at least this height [m]", low=0.2)
    max_height: float = param(
        2.5,
        "the per-frame pipeline and the brakes hold at most this height [m] (the mapping planner flies its "
        "band_centres wherever they lie)",
        low=0.5,
    )
    goal_approach: float = param(1.5, "inside this goal distance fly straight at a visible goal [m]", low=0.0)
    tube_follows_path: bool = param(
        False,
        "the mapping planner's current-frame tube check follows the map path's segments rather than the "
        "straight line to its next vertex, extended to slow_clearance (a wall beyond a corner of the path "
        "does not brake it); pixels at the minimum depth still brake along the straight line",
    )
    stop_clearance: float = param(1.0, "brake and turn when the swept volume is this near [m]", low=0.9)
    slow_clearance: float = param(2.2, "full speed only when the swept volume is this clear [m]", low=0.95)
    tube_margin: float = param(0.12, "clearance added to the copter's half width/height in tube checks [m]", low=0.0)
    route_tube_extra: float = param(
        1.0, "the route is taken when its tube is clear this far past the waypoint [m]", low=0.0
    )
    detour_commit_frames: int = param(6, "frames the route must stay clear before a detour is abandoned", low=1)
    height_hold_frames: int = param(25, "frames a climb/descent around an obstacle is held after it is lost", low=0)


def load_expert_config(name_or_path: str = "default", **overrides: Any) -> ExpertConfig:
    """An expert preset (``configs/expert/<name>.yaml``) or YAML path, with keyword overrides."""
    data = load_preset(name_or_path, "expert")
    data.update(overrides)
    return build(ExpertConfig, data, prefix="expert.")


#: The memory resolution [m] the mapping planner's sample densities were tuned at (configs/expert/default.yaml).
_TUNED_RESOLUTION = 0.1


def _fine_factor(coarse: float, fine: float) -> int:
    """How many times finer [1] a ``fine`` cell [m] is than a ``coarse`` one, rounded up; 1 if not finer."""
    return max(1, math.ceil(coarse / fine - 1e-9))


@dataclass(frozen=True)
class KnownMap:
    """What is known before an episode starts (DESIGN.md): the floor map (walls and doors only, no
    clutter) and where the goal lies on it, which ties the map to the copter's odometry frame."""

    walls: np.ndarray
    """``(K, 2)`` world centres [m] of the floor map's wall cells."""
    goal_xy: np.ndarray
    """``(2,)`` world position of the goal [m]."""
    cell: float = 0.1
    """The floor map's cell size [m]: a memory at this resolution or coarser gets each wall cell in one of its
    cells, gap-free; a finer one gets each wall cell as a block of sub-cells (:meth:`wall_points`)."""

    def wall_points(self, resolution: float) -> np.ndarray:
        """``(K', 2)`` world points [m] that mark the walls gap-free in a memory of ``resolution`` [m]: the
        wall cells' centres, each spread over ``n x n`` sub-cell centres where the memory is ``n`` times finer."""
        n = _fine_factor(self.cell, resolution)
        if n == 1:
            return self.walls
        sub = (np.arange(n) + 0.5) * (self.cell / n) - self.cell / 2.0  # [m] sub-cell centres in a cell
        grid = np.stack(np.meshgrid(sub, sub, indexing="ij"), axis=-1).reshape(-1, 2)
        return (self.walls[:, None, :] + grid[None, :, :]).reshape(-1, 2)

    @classmethod
    def of_world(cls, world: Any) -> KnownMap:
        """From a :class:`falter_gym.envs.world.World`: its ``floor_map`` and ``goal`` only."""
        fm = world.floor_map
        centres = fm.cells_to_world(np.argwhere(fm.occupancy))
        return cls(centres, np.asarray(world.goal, float)[:2].copy(), float(fm.resolution))


@dataclass
class ExpertMemory:
    """The expert's recurrent state for one env: the spiral's last end point and the Kalman state."""

    spiral_end: tuple[float, float] | None = None
    kalman: KalmanState | None = None
    last_far: float | None = None
    hold_height: float | None = None
    hold_frames: int = 0
    turn: float = 0.0
    route_clear_frames: int = 0
    yaw: float = 0.0
    yaw_rate: float = 0.0
    goal_odom: np.ndarray | None = None
    obstacles: ObstacleMap | None = None
    band: int = 0
    path: np.ndarray | None = None
    margin: float = 0.0
    side: int = 0
    known_map: KnownMap | None = None
    trail: list[tuple[float, float, float]] = field(default_factory=list)
    """Flown positions ``(x, y, height)`` [m] in the odometry frame, one per ``map_resolution`` moved."""
    stuck: int = 0
    stuck_at: np.ndarray | None = None
    """Where the copter first flew again after braking ``stuck`` frames (``stuck_progress``) [m]."""
    brake_height: float | None = None
    backtrack_left: float = 0.0
    """Distance [m] still to retreat along the trail (0: not retreating)."""
    probes: int = 0
    """Retreats made to observe a gap under/over an obstacle (``probe_retreats``)."""
    frozen: int = 0
    """Map-planner frames without a path since it last flew with a normal margin (``squeeze_after``)."""
    map_speed: float = 0.0
    """The last frame's horizontal speed command of the mapping planner, fraction of max_speed (0 after any
    other mode's frame; ``map_speed_rise``)."""
    peeks: int = 0
    """Frames in a row turned in place to look at unobserved cells beside the path (``peek_frames``)."""
    looks: int = 0
    """Height changes made to look through an unobserved gap (``look_changes``)."""
    look_height: float | None = None
    """Height [m] of the look under way (None: none)."""
    look_frames: int = 0
    """Frames the look under way has lasted (``look_frames``)."""
    stalls: int = 0
    """Stalls since the last own route was planned (``reroute_stalls``)."""
    route: Route | None = None
    """The copter's own route to the goal in the odometry frame (None: the env's route)."""

    def world_offset(self) -> np.ndarray | None:
        """``world - odometry`` ``(2,)`` [m] (the goal is fixed in both frames), once the first frame has
        placed the goal in odometry; None before that or without the known floor map."""
        if self.known_map is None or self.goal_odom is None:
            return None
        return self.known_map.goal_xy - self.goal_odom


@dataclass(frozen=True)
class Camera:
    """What the expert knows of the sensor and the action scaling (from the env's config)."""

    width: int
    height: int
    hfov_deg: float = 57.0
    vfov_deg: float = 43.0
    min_depth: float = 0.9
    max_depth: float = 3.0
    max_speed: float = 1.5
    max_yaw_rate: float = 1.0
    copter_width: float = 0.76
    copter_height: float = 0.25
    camera_offset: tuple[float, float, float] = (0.25, 0.0, -0.08)
    ceiling: float = 3.0
    dt: float = 1.0 / 15.0


#: Every :attr:`PlanResult.mode` a planner frame can end in (``plan``: the thesis planner's path; the mapping
#: planner's ``goal``, ``route``, ``brake``, ``backtrack``, ``look``, ``climb`` and ``map``), in the order whose
#: indices ``falter imitate`` records as the expert's mode (``ImitateConfig.mode_weight``).
PLAN_MODES: tuple[str, ...] = ("plan", "goal", "route", "brake", "backtrack", "look", "climb", "map")


@dataclass
class PlanResult:
    """One frame's plan, for inspection and figures."""

    action: np.ndarray
    binary: np.ndarray
    target_px: tuple[float, float] | None = None
    filtered_px: tuple[float, float] | None = None
    far: float | None = None
    path: np.ndarray | None = None
    smooth_path: np.ndarray | None = None
    mode: str = "plan"
    extra: dict[str, Any] = field(default_factory=dict)


@dataclass
class _FrameCache:
    """One mapping-planner frame's band windows ``(occupied, corner, hidden)`` and their inflations, so
    that the bands, targets and margins tried in one frame do not recompute them."""

    views: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray | None]] = field(default_factory=dict)
    grids: dict[tuple[int, float, bool], np.ndarray] = field(default_factory=dict)
    cone: np.ndarray | None = None
    goals: dict[tuple[int, tuple[int, ...], tuple[int, ...]], tuple[int, int] | None] = field(default_factory=dict)
    walls: np.ndarray | None = None
    """The window's known walls, grown by one cell (:meth:`FalterExpert._known_window`)."""
    windows: dict[tuple[int, int, bool], tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)
    labels: dict[int, np.ndarray] = field(default_factory=dict)
    """:func:`gridsearch.components` of the frame's (read-only, cached) grids, by ``id``."""
    transits: dict[int, np.ndarray] = field(default_factory=dict)
    """Per band: the window's cells where the layered search may change height (``_layered_path``)."""
    grow_hidden: bool = True
    """The hidden cells of the band views are grown by ``hidden_radius`` (where it is set)."""

    def connected(self, grid: np.ndarray, a: tuple[int, ...], b: tuple[int, ...]) -> bool:
        """False when no path joins cells ``a`` and ``b`` of the frame's ``grid`` (then ``astar`` finds
        none); True when one does or when either cell is occupied (``astar`` decides)."""
        labels = self.labels.get(id(grid))
        if labels is None:
            labels = self.labels[id(grid)] = gridsearch.components(grid)
        return bool(labels[a] == labels[b] or labels[a] == 0 or labels[b] == 0)

    def window(
        self, omap: ObstacleMap, band: int, p: np.ndarray, half: int, min_hits: int, unseen_blocks: bool = False
    ) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`ObstacleMap.window` around the frame's position ``p`` (the same in every call of one
        frame), computed once per band and kind (read-only result)."""
        key = (band, min_hits, unseen_blocks)
        hit = self.windows.get(key)
        if hit is None:
            hit = self.windows[key] = band_window(omap, band, p, half, min_hits, unseen_blocks)
            hit[0].flags.writeable = False
        return hit

    def inflated(self, band: int, occ: np.ndarray, radius: float, hidden: np.ndarray | None = None) -> np.ndarray:
        """``occ`` grown by ``radius`` [cells], plus the ``hidden`` cells when given (read-only result)."""
        key = (band, float(radius), hidden is not None)
        grid = self.grids.get(key)
        if grid is None:
            grid = inflate(occ, radius)
            if hidden is not None:
                grid |= hidden
            grid.flags.writeable = False
            self.grids[key] = grid
        return grid


_TUBE_CHECK_DEG = 25.0
"""Path bearings [deg] the current frame's tube check covers (inside the 28.5 deg half field of view, with
room for the copter's half width at the stop distance)."""
_RETREAT_LOOKAHEAD = 0.4
"""How far along the trail a retreating copter steers ahead of its nearest trail point [m]."""
_RETREAT_TURNS_DEG = (0.0, 45.0, -45.0, 90.0, -90.0)
"""Directions tried for a trail extension (``retreat_into_seen``), from straight away from the waypoint [deg]."""


def _norm(v: np.ndarray) -> float:
    """``float(np.linalg.norm(v))`` of one vector, bit for bit (the same ``dot`` and square root, as
    :func:`numpy.linalg.norm` computes it), without its per-call overhead (several calls a frame)."""
    x = np.asarray(v)
    if x.dtype.kind not in "fc":  # (np.issubdtype(dtype, np.inexact), without its cost)
        x = x.astype(float)
    x = x.ravel()
    sq = x.dot(x)
    return math.sqrt(sq) if x.dtype == np.float64 else float(np.sqrt(sq))  # (float32 in float32)


def _window_cell(omap: ObstacleMap, xy: np.ndarray, lo: np.ndarray) -> tuple[int, int]:
    """The cell of odometry point ``xy`` [m] in the window whose corner cell is ``lo``, as Python ints."""
    row, col = omap.cell(xy)
    return row - int(lo[0]), col - int(lo[1])


def _tilt(roll: float, pitch: float) -> np.ndarray:
    """Rotation ``Ry(pitch) Rx(roll)`` (3, 3) from the tilted body frame to the yaw frame; angles [rad]."""
    cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
    return np.array([[cp, sp * sr, sp * cr], [0.0, cr, -sr], [-sp, cp * sr, cp * cr]])


def _path_length(p: np.ndarray, path_xy: np.ndarray) -> float:
    """Length [m] of the polyline from ``p`` (2,) through the waypoints ``path_xy`` (K, 2) [m]."""
    return float(np.linalg.norm(np.diff(np.vstack([p, path_xy]), axis=0), axis=1).sum())


def _takes_long_way(p: np.ndarray, ahead_path: np.ndarray, wp_path: np.ndarray, slack: float) -> bool:
    """True if the path from ``p`` toward the plan-ahead point (``ahead_path``) is longer than the path
    toward the waypoint (``wp_path``) plus ``slack`` [m] (the distance between the two points plus
    ``ahead_detour``): it does not pass by the waypoint but goes another, longer way. Points [m], ``(K, 2)``."""
    return _path_length(p, ahead_path) > _path_length(p, wp_path) + slack


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


class FalterExpert:
    """The FALTER planner as a policy: ``predict(obs, state, episode_start, deterministic)`` like SB3.

    Works on one observation (``depth (1, H, W)``, ``state (11,)``) or a VecEnv batch (leading axis).
    The recurrent state returned by :meth:`predict` is a tuple of :class:`ExpertMemory`, one per env.
    """

    def __init__(self, camera: Camera, config: ExpertConfig | None = None) -> None:
        self.camera = camera
        self.cfg = config or ExpertConfig()
        wh = self.cfg.planning_image_wh or (camera.width, camera.height)
        self.plan_wh = (int(wh[0]), int(wh[1]))
        self.scale = self.plan_wh[0] / 64.0  # Kalman variances are given at 64x48
        uu, vv = np.meshgrid(np.arange(camera.width), np.arange(camera.height))
        self.rays = pixel_to_camera(uu, vv, 1.0, camera.width, camera.height, camera.hfov_deg, camera.vfov_deg)
        # The mapping planner works on at most ~64 beams across (the thesis's 3072-beam sensor, ch. 7.1).
        self.map_stride = max(1, camera.width // 64)
        self.map_rays = self.rays[:: self.map_stride, :: self.map_stride]
        # Sample densities tuned at 0.1 m cells, n times denser in a memory n times finer (else its own disc
        # and the space between observed rays leave unobserved cells, which block).
        fine = _fine_factor(_TUNED_RESOLUTION, self.cfg.map_resolution)
        ang = np.linspace(0.0, 2.0 * np.pi, 16 * fine, endpoint=False)
        rr = np.linspace(0.0, camera.copter_width / 2.0 + self.cfg.map_margin, 4 * fine)
        self._own_disc = np.stack([np.outer(rr, np.cos(ang)).ravel(), np.outer(rr, np.sin(ang)).ravel()], axis=1)
        """``(64 n^2, 2)`` offsets [m] of the copter's own disc (its half width plus ``map_margin``) on 4 n rings."""
        # Observed-cell marking: every second mapping ray (every one from 0.05 m cells on), sampled every map
        # cell up to the camera's range.
        self._seen_stride = max(1, 2 // fine)
        self._seen_rays = self.map_rays[:: self._seen_stride, :: self._seen_stride].reshape(-1, 3)
        self._seen_steps = np.arange(0.0, camera.max_depth + 1e-9, self.cfg.map_resolution)
        self._band_column = np.asarray(self.cfg.band_centres, float)[:, None]
        self._camera_offset = np.asarray(camera.camera_offset, float)
        # Samples along a min-depth pixel's ray up to its clamped point, closer than a map cell apart.
        self._near_samples = int(math.ceil(camera.min_depth / (0.9 * self.cfg.map_resolution)))
        self._at_min = camera.min_depth + 1e-6  # [m] readings at most this are clamped: an obstacle nearer
        # Frames without a map path until observed_height_change is dropped.
        self._observed_until = self.cfg.observed_after or self.cfg.squeeze_after
        self._memory: list[ExpertMemory] = []
        self._cones: dict[int, tuple[np.ndarray, ...]] = {}
        self._far: dict[int, np.ndarray] = {}  # per window size: cells beyond hidden_radius's reach of the own disc
        self._ring_index: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self._index: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self.known_maps: Callable[[int], KnownMap] | None = None
        """Env index -> that env's :class:`KnownMap` at its current episode; set by :meth:`from_env`."""

    @classmethod
    def from_env(cls, env: Any, config: ExpertConfig | str | None = "default") -> FalterExpert:
        """Build the expert for a (possibly wrapped or vectorised) falter_gym env."""
        base = env
        if hasattr(env, "get_attr"):  # a VecEnv
            cfg, vehicle = env.get_attr("cfg", [0])[0], env.get_attr("vehicle", [0])[0]
        else:
            base = env.unwrapped
            cfg, vehicle = base.cfg, base.vehicle
        s = cfg.sensor
        camera = Camera(
            s.width,
            s.height,
            s.hfov_deg,
            s.vfov_deg,
            s.min_depth,
            s.max_depth,
            cfg.max_speed,
            cfg.max_yaw_rate,
            2.0 * vehicle.guard_radius,
            vehicle.body_height,
        )
        if isinstance(config, str):
            config = load_expert_config(config)
        expert = cls(camera, config)
        if hasattr(env, "get_attr"):
            expert.known_maps = lambda i: KnownMap.of_world(env.get_attr("world", [i])[0])
        else:
            expert.known_maps = lambda i: KnownMap.of_world(base.world)
        return expert

    # ------------------------------------------------------------------ SB3 API
    def predict(
        self,
        observation: dict[str, np.ndarray],
        state: tuple[ExpertMemory, ...] | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, tuple[ExpertMemory, ...]]:
        depth, vec = np.asarray(observation["depth"]), np.asarray(observation["state"])
        single = vec.ndim == 1
        if single:
            depth, vec = depth[None], vec[None]
        n = vec.shape[0]
        memory = list(state) if state is not None and len(state) == n else [self.new_memory(i) for i in range(n)]
        if episode_start is not None and state is not None:
            for i, start in enumerate(np.asarray(episode_start, dtype=bool).reshape(-1)[:n]):
                if start:
                    memory[i] = self.new_memory(i)
        actions = np.stack([self.plan(depth[i], vec[i], memory[i]).action for i in range(n)])
        return (actions[0] if single else actions), tuple(memory)

    def new_memory(self, env_index: int = 0) -> ExpertMemory:
        """A fresh memory for an episode starting in env ``env_index`` (with its known floor map)."""
        use_map = self.cfg.use_floor_map and self.cfg.planner == "mapping" and self.known_maps is not None
        return ExpertMemory(known_map=self.known_maps(env_index) if use_map else None)  # type: ignore[misc]

    # ------------------------------------------------------------------ one frame
    def rect_wh(self, far: float) -> tuple[int, int]:
        """Copter rectangle [px] at the planning resolution for free space at ``far`` [m]."""
        c = self.cfg
        bw, bh = c.base_rect_wh
        sx = self.plan_wh[0] / c.base_image_wh[0]
        sy = self.plan_wh[1] / c.base_image_wh[1]
        k = c.rect_margin * 3.0 / far
        w = int(min(self.plan_wh[0] - 1, max(1, round(bw * sx * k))))
        h = int(min(self.plan_wh[1] - 1, max(1, round(bh * sy * k))))
        return w, h

    def _planning_depth(self, raw: np.ndarray) -> np.ndarray:
        """Clamped depth [m] at the planning resolution from the raw ``(H, W)`` uint8 image."""
        cam = self.camera
        metres = depth_to_metres(raw, cam.min_depth, cam.max_depth)
        if self.plan_wh != (cam.width, cam.height):
            metres = cv2.resize(metres, self.plan_wh, interpolation=cv2.INTER_NEAREST)
        return metres

    def _project(self, v: np.ndarray) -> tuple[float, float] | None:
        """Pixel [px] at the planning resolution of a yaw-frame vector (forward, left, up), or None."""
        cam = self.camera
        uv = camera_to_pixel(np.asarray(v, float), self.plan_wh[0], self.plan_wh[1], cam.hfov_deg, cam.vfov_deg)
        if uv is None:
            return None
        u, v2 = uv
        if not (0.0 <= u < self.plan_wh[0] and 0.0 <= v2 < self.plan_wh[1]):
            return None
        return float(u), float(v2)

    def plan(self, depth_u8: np.ndarray, state: np.ndarray, memory: ExpertMemory) -> PlanResult:
        """One planner frame: ``depth_u8`` (1, H, W) or (H, W) uint8, ``state`` (15,) -> action in [-1, 1]^4."""
        c, cam = self.cfg, self.camera
        raw = np.asarray(depth_u8).reshape(cam.height, cam.width)
        wp, goal, height = state[_WP], state[_GOAL], float(state[_HEIGHT])
        wp_bearing = math.atan2(float(wp[1]), float(wp[0]))
        goal_dist = float(np.hypot(goal[0], goal[1]))
        # Obstacle points (tube checks, memory) come from at most ~64 beams across (the thesis's
        # 3072-beam sensor, ch. 7.1); the spiral search and the 3D A* see the planning resolution.
        k = self.map_stride
        coarse = depth_to_metres(raw[::k, ::k], cam.min_depth, cam.max_depth)
        depth: np.ndarray | None = None

        # Close to a visible goal with free space up to it: fly straight at it.
        if goal_dist < c.goal_approach:
            depth = self._planning_depth(raw)
            gpx = self._project(goal)
            if gpx is not None:
                w, h = self.rect_wh(3.0 * max(goal_dist, 0.95) / 3.0)
                x0, y0 = int(max(0, gpx[0] - w / 2)), int(max(0, gpx[1] - h / 2))
                window = depth[y0 : y0 + h, x0 : x0 + w]
                if window.size and float(window.min()) > min(goal_dist, cam.max_depth - 0.05):
                    return PlanResult(
                        self._command(np.asarray(goal, float), 0.5, wp_bearing, height),
                        np.zeros_like(depth, np.uint8),
                        mode="goal",
                    )

        if c.planner == "mapping":
            return self._plan_mapping(coarse, state, memory)
        if depth is None:
            depth = self._planning_depth(raw)
        min_area = int(round(c.min_blob_area * depth.size))
        turn_limit = math.radians(c.turn_in_place_deg)
        near = coarse < cam.max_depth - 1e-3
        points = self.map_rays[near] * coarse[near][:, None]  # (N, 3) obstacle points, camera frame [m]
        wp_dist = _norm(wp)
        if wp_dist > 1e-3 and abs(wp_bearing) < math.radians(cam.hfov_deg / 2.0):
            route_clear = self.tube_clearance(points, np.asarray(wp, float), wp_dist + c.route_tube_extra)
            memory.route_clear_frames = (
                memory.route_clear_frames + 1 if route_clear >= wp_dist + c.route_tube_extra else 0
            )
            if memory.route_clear_frames >= (c.detour_commit_frames if memory.kalman is not None else 1):
                far_clear = self.tube_clearance(points, np.asarray(wp, float), c.slow_clearance)
                speed = c.cruise * self._speed_factor(far_clear)
                speed = min(speed, max(0.15, goal_dist / 2.0))
                direction = np.asarray(wp, float).copy()
                direction[2] = self._hold_height(memory, height, float(direction[2]))
                memory.kalman, memory.spiral_end, memory.turn = None, None, 0.0
                return PlanResult(
                    self._command(direction, speed, wp_bearing, height),
                    np.zeros_like(depth, np.uint8),
                    mode="route",
                    extra={"clearance": far_clear},
                )
        start = self._project(wp)
        if start is None:
            start = memory.spiral_end
        if start is None:
            start = (self.plan_wh[0] / 2.0, self.plan_wh[1] / 2.0)

        area, binary, far = None, None, None
        # Thresholding commutes with nearest-neighbour upsampling: threshold the camera's image, then
        # upsample (the same binary image as thresholding the upsampled depth, at a hundredth of the cost).
        cam_metres = coarse if k == 1 else depth_to_metres(raw, cam.min_depth, cam.max_depth)
        for far in c.far_levels:
            binary = binary_depth(cam_metres, far_m=far, near_m=cam.min_depth)
            if self.plan_wh != (cam.width, cam.height):
                binary = cv2.resize(binary, self.plan_wh, interpolation=cv2.INTER_NEAREST)
            binary = remove_small_blobs(binary, min_area)
            area = find_safe_area(binary, self.rect_wh(far), start)
            if area is not None:
                break
        assert binary is not None and far is not None
        if area is None:
            memory.kalman, memory.spiral_end, memory.last_far = None, None, None
            return PlanResult(self._brake_and_turn(depth, wp_bearing, height, memory), binary, mode="brake")

        memory.spiral_end = (float(area.end[0]), float(area.end[1]))
        q = c.kalman_sensor_var * self.scale**2
        memory.kalman = filter_step(
            memory.kalman, np.asarray(area.centre, float), q, c.kalman_process_var * self.scale**2
        )
        memory.last_far = far
        target = (float(memory.kalman.x[0]), float(memory.kalman.x[1])) if memory.kalman else area.centre

        path = plan_path_3d(
            depth,
            target,
            self.rect_wh(far),
            layer_spacing_m=c.layer_spacing,
            near_m=cam.min_depth,
            far_m=far,
            margin_m=c.astar_margin,
            hfov_deg=cam.hfov_deg,
            vfov_deg=cam.vfov_deg,
        )
        if path is None or len(path) < 2:
            end = pixel_to_camera(
                target[0], target[1], far, self.plan_wh[0], self.plan_wh[1], cam.hfov_deg, cam.vfov_deg
            )
            path = np.stack([np.zeros(3), np.asarray(end, float)])
        else:
            path = np.vstack([np.zeros(3), path])
        smooth = cubic_interpolate(path, steps=10)
        ahead = np.flatnonzero(np.linalg.norm(smooth, axis=1) >= min(c.lookahead, far))
        steer = smooth[ahead[0]].copy() if len(ahead) else smooth[-1].copy()
        speed = c.cruise * (
            c.min_speed + (1.0 - c.min_speed) * (far - c.far_levels[-1]) / max(c.far_levels[0] - c.far_levels[-1], 1e-6)
        )
        clearance = self.tube_clearance(points, steer, c.slow_clearance)
        if clearance < c.stop_clearance:
            memory.kalman, memory.spiral_end = None, None
            return PlanResult(self._brake_and_turn(depth, wp_bearing, height, memory), binary, mode="brake")
        memory.turn = 0.0
        speed *= self._speed_factor(clearance)
        if abs(wp_bearing) > turn_limit:
            speed *= 0.2
        speed = min(speed, max(0.15, goal_dist / 2.0))
        steer[2] = self._hold_height(memory, height, float(steer[2]))
        action = self._command(steer, speed, wp_bearing, height)
        return PlanResult(
            action,
            binary,
            (float(area.centre[0]), float(area.centre[1])),
            target,
            far,
            path,
            smooth,
            extra={"clearance": clearance},
        )

    # ------------------------------------------------------------------ mapping planner
    def _localise(self, state: np.ndarray, memory: ExpertMemory) -> np.ndarray:
        """Dead-reckon yaw (eq. 8.1 on the yaw rate) and place the copter in the odometry frame from the
        goal vector: the goal is fixed there, so ``p = goal - R(yaw) g``. Returns ``p`` (2,) [m]."""
        goal_y = np.asarray(state[_GOAL], float)
        rate = float(state[9])
        heading = math.atan2(float(state[_YAW_SIN]), float(state[_YAW_COS]))
        if memory.goal_odom is None:
            memory.yaw, memory.yaw_rate = heading, rate
            memory.goal_odom = rotate_z(goal_y[:2], heading)
            c = self.cfg
            memory.obstacles = ObstacleMap.empty(c.map_extent, c.map_resolution, c.band_centres, c.band_half)
            offset = memory.world_offset()
            if memory.known_map is not None and offset is not None:
                memory.obstacles.add_known(memory.known_map.wall_points(c.map_resolution) - offset)
        else:
            memory.yaw = (
                heading if self.cfg.use_compass else odometry_step(memory.yaw, memory.yaw_rate, rate, self.camera.dt)
            )
            memory.yaw_rate = rate
        return memory.goal_odom - rotate_z(goal_y[:2], memory.yaw)

    def observe(self, depth_u8: np.ndarray, state: np.ndarray, memory: ExpertMemory) -> np.ndarray:
        """Update ``memory``'s obstacle map (dead-reckoned pose, obstacle points, observed cells) from one
        frame, without planning: what the mapping planner does first in every frame, for a policy that
        wants the expert's memory but not its decisions (:mod:`falter_gym.agents.memory`). Returns the
        copter's odometry position ``(2,)`` [m]."""
        cam, k = self.camera, self.map_stride
        raw = np.asarray(depth_u8).reshape(cam.height, cam.width)
        return self._update_memory(depth_to_metres(raw[::k, ::k], cam.min_depth, cam.max_depth), state, memory)[0]

    def _update_memory(
        self, depth: np.ndarray, state: np.ndarray, memory: ExpertMemory
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Localise and map one frame (``depth`` clamped metres at the mapping resolution). Returns the
        odometry position ``(2,)`` [m], the blob-filtered binary image and the obstacle points ``(N, 3)``
        in the camera frame [m]."""
        c, cam = self.cfg, self.camera
        min_area = int(round(c.min_blob_area * depth.size))
        binary = remove_small_blobs(binary_depth(depth, far_m=cam.max_depth, near_m=cam.min_depth), min_area)
        height, roll, pitch = float(state[_HEIGHT]), float(state[_ROLL]), float(state[_PITCH])
        p = self._localise(state, memory)
        tilt = _tilt(roll, pitch)
        pts = self._map_points(depth, binary, p, height, memory, tilt)
        self._mark_seen(depth, p, height, memory, tilt)
        return p, binary, pts

    def _map_points(
        self,
        depth: np.ndarray,
        binary: np.ndarray,
        p: np.ndarray,
        height: float,
        memory: ExpertMemory,
        tilt: np.ndarray,
    ) -> np.ndarray:
        """Add this frame's obstacle pixels to the memory (``tilt``: the copter's roll and pitch as
        :func:`_tilt`); returns them in the camera frame ``(N, 3)``.

        A pixel reading the sensor's minimum depth sees an obstacle nearer than that (DESIGN.md: clamped
        to 0.9 m), so its point at 0.9 m lies behind the obstacle. With ``map_skip_near`` such a pixel is
        not mapped when its ray meets a known wall (the floor map) before 0.9 m: the point would land
        beyond the wall, in the door beside it. Near clutter is still mapped (its direction matters when
        passing under or over it), and every pixel counts for the current frame's tube checks (the
        returned points)."""
        cam = self.camera
        omap = memory.obstacles
        assert omap is not None
        at_min = self._at_min
        obstacle = binary > 0
        z_lo, z_hi = 0.15, cam.ceiling - 0.15
        pts = map_frame_points(
            omap, self.map_rays, depth, obstacle, self._camera_offset, tilt, p, memory.yaw, height, z_lo, z_hi,
            at_min if self.cfg.map_skip_near else None, self._near_samples,
        )  # fmt: skip
        fill = self.cfg.near_fill
        if fill is not None:
            near = obstacle & (depth <= at_min)
            if near.any():
                if omap.known is not None:  # (the rays' clamped points tested, as map_skip_near does)
                    near[near] = ~rays_meet_known(
                        self.map_rays[near] * cam.min_depth, self._camera_offset, tilt, p, memory.yaw, omap.known,
                        omap.resolution, self._near_samples,
                    )  # fmt: skip
                map_frame_points(
                    omap, self.map_rays, np.full(depth.shape, fill), near, self._camera_offset, tilt, p, memory.yaw,
                    height, z_lo, z_hi, None, self._near_samples,
                )  # fmt: skip
        return pts

    def _mark_seen(
        self,
        depth: np.ndarray,
        p: np.ndarray,
        height: float,
        memory: ExpertMemory,
        tilt: np.ndarray,
    ) -> None:
        """Mark, per height band, the floor cells the camera looked through: each (sub-sampled) pixel's ray,
        tilted by the copter's roll and pitch (``tilt``, as :func:`_tilt`), observes a band over the stretch where the ray's
        height lies inside it, up to its reading. Plus the copter's own disc in the bands its body occupies
        (not in the band of an obstacle it flies under)."""
        c = self.cfg
        omap = memory.obstacles
        assert omap is not None
        rays = self._seen_rays @ tilt.T
        reach = depth[:: self._seen_stride, :: self._seen_stride].reshape(-1)
        cam_body = tilt @ self._camera_offset
        hc = height + cam_body[2]
        steps = self._seen_steps
        off = cam_body[:2]
        # All bands at once: band k's stretch of each ray is where its height lies in [lo_k, hi_k].
        centres = self._band_column
        lo, hi = centres - c.band_half - hc, centres + c.band_half - hc  # (bands, 1)
        assert omap.seen is not None
        mark_band_rays(omap.seen, p, off, rays, reach, lo, hi, c.map_resolution, steps, memory.yaw, omap.resolution)
        for k, zc in enumerate(c.band_centres):  # only the bands the copter's body sweeps at this height
            if abs(zc - height) <= c.band_half:
                mark_points_seen(omap, p, self._own_disc, k)

    def _plan_mapping(self, depth: np.ndarray, state: np.ndarray, memory: ExpertMemory) -> PlanResult:
        """The mapping planner's frame; ``depth`` clamped metres at the mapping resolution (the camera's,
        sub-sampled by ``map_stride``)."""
        c, cam = self.cfg, self.camera
        wp, goal, height = np.asarray(state[_WP], float), np.asarray(state[_GOAL], float), float(state[_HEIGHT])
        goal_dist = float(np.hypot(goal[0], goal[1]))
        p, binary, pts = self._update_memory(depth, state, memory)
        last_speed, memory.map_speed = memory.map_speed, 0.0  # (kept only by a map-path frame, below)
        omap = memory.obstacles
        assert omap is not None
        if c.retreat_into_seen and memory.stuck >= c.stuck_frames:
            self._extend_trail(omap, p, wp, c.backtrack_distance, memory)
        if memory.stuck >= c.stuck_frames:
            if c.reroute_stalls is not None:
                memory.stalls += 1
                if memory.stalls >= c.reroute_stalls:
                    memory.route, memory.stalls = self._own_route(omap, p, memory), 0
                    memory.path, memory.side = None, 0
            if len(memory.trail) > 1:
                memory.backtrack_left, memory.stuck = c.backtrack_distance, 0
            elif c.reroute_stalls is not None:
                memory.stuck = 0
            memory.stuck_at = None
        if memory.backtrack_left > 0.0:
            retreat = self._retreat(p, height, memory)
            if retreat is not None:
                return PlanResult(retreat, binary, mode="backtrack")
            if c.band_after_retreat:  # the retreat followed the trail's heights: the band is where it ended
                memory.band = int(np.argmin(np.abs(np.asarray(c.band_centres) - height)))
        if memory.look_height is not None:
            if abs(memory.look_height - height) > c.height_tolerance and memory.look_frames < c.look_frames:
                return PlanResult(self._look(wp, height, memory), binary, mode="look")
            memory.look_height = None
        if not memory.trail or math.dist(memory.trail[-1][:2], p) >= c.map_resolution:
            memory.trail.append((float(p[0]), float(p[1]), height))
        ahead_along: np.ndarray | None = None
        if memory.route is not None:  # the own route's waypoint, as far ahead as the env's
            s_here, _ = memory.route.project(p)
            look = max(float(np.hypot(wp[0], wp[1])), 0.5)
            wp = np.array([*rotate_z(memory.route.point_at(s_here + look) - p, -memory.yaw), wp[2]])
            ahead_along = memory.route.point_at(s_here + c.plan_ahead)
        wp_odom = p + rotate_z(wp[:2], memory.yaw)
        nominal = height + float(wp[2])
        res = c.map_resolution
        half = int(round(c.map_window / res))
        # Look further ahead than the route waypoint along its direction (while the goal is further), so
        # that obstacles are planned around early; fall back to the waypoint itself (route corners).
        ahead = wp_odom - p
        dist = _norm(ahead)
        targets = [wp_odom]
        if 1e-6 < dist < c.plan_ahead and goal_dist > c.plan_ahead:
            targets.insert(0, p + ahead / dist * c.plan_ahead if ahead_along is None else ahead_along)
        # Fly at the nominal height whenever a path exists there; change height only when it is blocked.
        # With vertical_first, a band whose gap under/over the obstacle blocking the straight corridor has
        # been observed comes first: committing to it while the obstacle's edge is still in view (and taking
        # the shorter way over/under rather than a detour around it).
        order = (
            [0]
            + ([memory.band] if memory.band else [])
            + [k for k in range(1, len(c.band_centres)) if k != memory.band]
        )
        frame = _FrameCache()  # band windows and their inflations, this frame
        clears, unobserved = self._other_bands_clear(omap, p, targets[0], half, height, frame)
        look_back = max(0.0, min(unobserved.values(), default=0.0))
        if c.vertical_first:
            clear = sorted((k for k, ok in clears.items() if ok), key=lambda k: (k != memory.band, k))
            order = clear + [k for k in order if k not in clear]
        # Prefer a band in which the target itself is reachable; else the nominal band's partial path
        # (up to the free cell nearest the target).
        fallback = [0, memory.band] if c.partial_in_current_band and memory.band else [0]  # partial-path bands
        unclear_ok = c.unclear_bands_after is not None and memory.frozen >= c.unclear_bands_after

        def select(frame: _FrameCache) -> tuple[tuple[float, int, np.ndarray, float] | None, bool, bool]:
            """The band (or layered) path of this frame's targets on ``frame``'s grids: ``(best, layered,
            reachable)``, ``best`` None when no band has even a partial path."""
            best: tuple[float, int, np.ndarray, float] | None = None
            layered = False
            for require in (True, False) if self.cfg.prefer_reachable_band else (False,):
                if not require and c.layered_bands:  # no band alone reaches the target: across the bands
                    leg = self._layered_leg(omap, p, height, targets, half, memory, frame)
                    if leg is not None:
                        k, path_xy = leg
                        best, layered = (0.0, k, path_xy, c.band_centres[k] if k else nominal), True
                        break
                for k in order if (require or not self.cfg.prefer_reachable_band) else fallback:
                    if k and k != memory.band and not clears[k] and not (require and unclear_ok):
                        continue
                    path_xy = None

                    def search(
                        target: np.ndarray, margin: float, k: int = k, require: bool = require
                    ) -> np.ndarray | None:
                        prev = memory.path if (k == memory.band and margin == memory.margin) else None
                        return self._band_path(
                            omap,
                            k,
                            p,
                            target,
                            half,
                            (cam.copter_width / 2.0 + margin) / res,
                            prev,
                            memory.side,
                            require,
                            memory.yaw,
                            frame,
                            squeeze=k == memory.band,
                            climb=bool(k) and c.band_centres[k] > height,
                            observed=c.observed_height_change and memory.frozen < self._observed_until,
                        )

                    for i, target in enumerate(targets):
                        ladder = (c.map_margin, max(c.map_margin / 3.0, c.min_margin), c.min_margin)
                        if c.squeeze_margin is not None and memory.frozen >= c.squeeze_after:
                            ladder = (*ladder, c.squeeze_margin)
                        ladder = tuple(dict.fromkeys(ladder))  # each margin once
                        if memory.path is not None and k == memory.band:  # keep the current detour's margin first
                            ladder = (memory.margin, *[m for m in ladder if m != memory.margin])
                        for margin in ladder:
                            path_xy = search(target, margin)
                            if path_xy is not None:
                                memory.margin = margin
                                break
                        if path_xy is not None and i + 1 < len(targets) and c.ahead_detour is not None:
                            # The plan-ahead point extrapolates the waypoint's direction: where the route turns
                            # at the waypoint it may lie behind a wall, reached only the long way round.
                            alt = search(targets[-1], memory.margin)
                            beyond = _norm(target - targets[-1])
                            if alt is not None and _takes_long_way(p, path_xy, alt, beyond + c.ahead_detour):
                                path_xy = alt
                        if path_xy is not None:
                            break
                    if path_xy is not None:
                        best = (0.0, k, path_xy, c.band_centres[k] if k else nominal)
                        break
                if best is not None:
                    break
            reachable = best is not None and (layered or require)
            return best, layered, reachable

        margin_before = memory.margin
        best, layered, reachable = select(frame)
        if c.hidden_radius and not reachable:  # blocked perhaps only by the grown unobserved cells
            plain = _FrameCache(windows=frame.windows, cone=frame.cone, walls=frame.walls, grow_hidden=False)
            memory.margin = margin_before
            plain_best, plain_layered, plain_reachable = select(plain)
            if plain_reachable and plain_best is not None and memory.peeks < c.peek_frames:
                memory.peeks += 1
                look_at = self._peek_at(omap, plain_best[1], plain_best[2], p, frame, plain)
                if look_at is not None:
                    memory.path = None
                    return PlanResult(
                        self._peek(look_at - p, height, memory), binary, mode="brake", extra={"why": "peek"}
                    )
            best, layered, reachable, frame = plain_best, plain_layered, plain_reachable, plain
        elif reachable:
            memory.peeks = 0
        if not reachable and unobserved and memory.looks < c.look_changes:
            # The gap under/over the obstacle in the way is unobserved: change height in place to the
            # band of that gap, where the camera looks straight through it (a descent sees under a hanging
            # obstacle from any distance, where backing off to see it may take more room than there is).
            for k in sorted(unobserved):
                if self._band_path(
                    omap, k, p, p, half, (cam.copter_width / 2.0 + c.min_margin) / res, yaw=memory.yaw,
                    frame=frame, squeeze=False, climb=c.band_centres[k] > height, observed=True,
                ) is not None:  # fmt: skip
                    memory.looks += 1
                    memory.look_height, memory.look_frames = c.band_centres[k], 0
                    return PlanResult(self._look(wp, height, memory), binary, mode="look", extra={"band": k})
        if not reachable and look_back > 0.0 and memory.probes < c.probe_retreats and c.retreat_into_seen:
            self._extend_trail(omap, p, wp, look_back, memory)
        if not reachable and look_back > 0.0 and memory.probes < c.probe_retreats and len(memory.trail) > 1:
            # The target is out of reach in every band, and the gap under/over the obstacle in the way
            # is unobserved because the camera came too close to look under/over it: back off and look.
            memory.probes += 1
            memory.backtrack_left, memory.stuck = look_back, 0
            retreat = self._retreat(p, height, memory)
            if retreat is not None:
                return PlanResult(retreat, binary, mode="backtrack", extra={"why": "look"})
        if best is None:
            memory.path = None
            memory.frozen += 1
            return PlanResult(
                self._map_brake(depth, math.atan2(wp[1], wp[0]), height, memory),
                binary,
                mode="brake",
                extra={"why": "no path"},
            )
        _, memory.band, path_xy, target_h = best
        memory.path = path_xy
        if memory.margin != c.squeeze_margin:
            memory.frozen = 0
        memory.side = self._detour_side(path_xy, p)
        steer_at = 1 if len(path_xy) > 1 else None  # the path vertex steered at (None: the waypoint)
        if steer_at is not None and _norm(path_xy[1] - p) < 0.3 and len(path_xy) > 2:
            steer_at = 2
        steer_odom = wp_odom if steer_at is None else path_xy[steer_at]
        d_xy = rotate_z(steer_odom - p, -memory.yaw)
        dz = target_h - height
        bearing = math.atan2(d_xy[1], d_xy[0])
        tolerance = c.height_tolerance
        if memory.band == 0 and c.nominal_height_tolerance is not None:
            tolerance = c.nominal_height_tolerance
        stop_at = tolerance if c.height_slowdown is None else max(tolerance, c.height_slowdown)
        if abs(dz) > stop_at:
            # Change height first, in place (the memory says this cell is free in the target band); a
            # brake after it holds the height it has reached.
            memory.brake_height = None
            up = c.vertical_gain * dz / cam.max_speed
            action = np.array([0.0, 0.0, up, c.yaw_gain * bearing / cam.max_yaw_rate], dtype=np.float32)
            return PlanResult(np.clip(action, -1.0, 1.0), binary, mode="climb", extra={"band": memory.band})
        direction = np.array([d_xy[0], d_xy[1], 0.0])
        clear = c.slow_clearance
        if abs(bearing) < math.radians(_TUBE_CHECK_DEG):  # the current frame checks the path at the target height
            pts_h = pts - np.array([0.0, 0.0, dz])
            if c.tube_follows_path:  # along the path's segments from the steered vertex on
                ahead_xy = d_xy[None] if steer_at is None else rotate_z(path_xy[steer_at:] - p, -memory.yaw)
                vertices = np.column_stack([ahead_xy, np.zeros(len(ahead_xy))])
                clear = self.path_clearance(pts_h, vertices, c.slow_clearance, memory.margin)
                near = depth[binary > 0] <= self._at_min  # (an obstacle nearer than 0.9 m, how near unknown)
                if near.any():  # the straight line toward the next vertex, as without tube_follows_path
                    clear = min(clear, self.tube_clearance(pts_h[near], direction, c.slow_clearance, memory.margin))
            else:
                clear = self.tube_clearance(pts_h, direction, c.slow_clearance, memory.margin)
        if clear < c.stop_clearance:  # (keeps the side of a turn already under way: no dithering)
            return PlanResult(
                self._map_brake(depth, bearing, height, memory),
                binary,
                mode="brake",
                extra={"why": "tube", "clearance": clear},
            )
        memory.turn, memory.brake_height = 0.0, None
        if memory.stuck and c.stuck_progress is not None:  # (stuck is kept until the copter has got away)
            if memory.stuck_at is None:
                memory.stuck_at = p.copy()
            elif math.dist(memory.stuck_at, p) >= c.stuck_progress:
                memory.stuck, memory.stuck_at = 0, None
        else:
            memory.stuck = 0
        # Known-free space around the path: fly the path direction itself (sideways too), slower while the
        # camera does not yet look along it, and turn the camera toward it.
        speed = c.cruise * self._speed_factor(clear) * (0.4 + 0.6 * max(0.0, math.cos(bearing)))
        if abs(bearing) > math.radians(c.map_turn_first_deg):
            speed *= 0.2  # turn the camera toward the path before moving along it
        speed = min(speed, max(0.15, goal_dist / 2.0), max(0.15, _norm(d_xy) * 1.5))
        if abs(dz) > tolerance:  # height_slowdown: tolerance < |dz| <= stop_at here, slower the further off
            speed *= (stop_at - abs(dz)) / (stop_at - tolerance)
        if c.map_speed_rise is not None:
            speed = min(speed, last_speed + c.map_speed_rise)
        memory.map_speed = speed
        horiz = d_xy / max(_norm(d_xy), 1e-6)
        up = c.vertical_gain * dz / cam.max_speed
        yaw = c.yaw_gain * bearing / cam.max_yaw_rate
        action = np.clip(np.array([speed * horiz[0], speed * horiz[1], up, yaw], dtype=np.float32), -1.0, 1.0)
        return PlanResult(
            action,
            binary,
            mode="map",
            path=np.column_stack([path_xy, np.full(len(path_xy), target_h)]),
            extra={"clearance": clear, "band": memory.band, **({"layered": True} if layered else {})},
        )

    def _extend_trail(
        self, omap: ObstacleMap, p: np.ndarray, wp: np.ndarray, distance: float, memory: ExpertMemory
    ) -> None:
        """Make the own trail at least ``distance`` [m] long for a back-off (``retreat_into_seen``): a point
        before its start, straight away from the route waypoint ``wp`` (yaw frame [m]) or turned from that by
        up to 90 deg, reached in a straight line through cells observed free at cruise height (guard radius
        plus ``min_margin``): the furthest such point up to the length missing, in the first direction
        that gives all of it, else the one that gives most. Leaves the trail alone when it is long enough or
        no such point exists at least two map cells away."""
        c, cam = self.cfg, self.camera
        trail = memory.trail
        length = sum(math.dist(a[:2], b[:2]) for a, b in zip(trail[:-1], trail[1:]))
        need = distance - length
        if need < c.map_resolution:
            return
        start = np.asarray(trail[0][:2], float) if trail else np.asarray(p, float)
        away = -rotate_z(np.asarray(wp[:2], float), memory.yaw)
        norm = _norm(away)
        if norm < 1e-6:
            return
        half = int(round(c.map_window / c.map_resolution))
        occ, lo = omap.window(0, p, half, c.map_min_hits)
        unseen, _ = omap.window(0, p, half, 10**6, unseen_blocks=True)
        grid = inflate(occ, (cam.copter_width / 2.0 + c.min_margin) / c.map_resolution) | unseen
        a = tuple(int(v) for v in omap.to_cell(start) - lo)
        steps = np.arange(need, 2.0 * c.map_resolution - 1e-9, -c.map_resolution)  # [m], longest first
        best: tuple[float, np.ndarray] | None = None
        for turn_deg in _RETREAT_TURNS_DEG:
            direction = rotate_z(away / norm, math.radians(turn_deg))
            for run in steps:  # the furthest observed-free point in this direction
                q = start + direction * run
                if gridsearch.line_of_sight(grid, a, tuple(int(v) for v in omap.to_cell(q) - lo)):
                    if best is None or run > best[0] + 1e-9:
                        best = (float(run), q)
                    break
            if best is not None and best[0] >= need - 1e-9:
                break
        if best is not None:  # sampled every map cell, as the flown trail
            h = trail[0][2] if trail else c.band_centres[0]
            run, q = best
            n = max(1, int(math.ceil(run / c.map_resolution)))
            trail[:0] = [(*(start + (q - start) * (i / n)).tolist(), h) for i in range(n, 0, -1)]

    def _own_route(self, omap: ObstacleMap, p: np.ndarray, memory: ExpertMemory) -> Route | None:
        """The copter's own route (vertices [m]) from ``p`` to the goal, both in the odometry frame: A* on the
        memory's cruise band (known walls and mapped obstacles, inflated by the guard radius plus
        ``min_margin``; unobserved space free) within the known walls' extent. None without known walls
        or when no route is free."""
        c, cam = self.cfg, self.camera
        known = omap.known
        if known is None or memory.goal_odom is None or not known.any():
            return None
        rows, cols = np.nonzero(known)
        ends = np.array([omap.to_cell(p), omap.to_cell(memory.goal_odom)])
        lo = np.maximum(np.minimum([rows.min(), cols.min()], ends.min(axis=0)) - 2, 0)
        hi = np.minimum(np.maximum([rows.max(), cols.max()], ends.max(axis=0)) + 3, omap.size)
        occ = omap.counts[0, lo[0] : hi[0], lo[1] : hi[1]] >= c.map_min_hits
        occ |= known[lo[0] : hi[0], lo[1] : hi[1]]
        grid = inflate(occ, (cam.copter_width / 2.0 + c.min_margin) / c.map_resolution)
        reach = max(c.escape_radius, cam.copter_width / 2.0 + c.min_margin) / c.map_resolution
        start = self._nearest_free(grid, tuple(int(v) for v in ends[0] - lo), reach)
        goal = self._nearest_free(grid, tuple(int(v) for v in ends[1] - lo), reach)
        if start is None or goal is None:
            return None
        cells = gridsearch.astar(grid, start, goal)
        if cells is None:
            return None
        return Route(omap.to_xy(np.asarray(gridsearch.simplify_path(grid, cells)) + lo))

    def _other_bands_clear(
        self, omap: ObstacleMap, p: np.ndarray, target: np.ndarray, half: int, height: float, frame: _FrameCache
    ) -> tuple[dict[int, bool], dict[int, float]]:
        """Per band ``k >= 1``: True if the straight corridor toward ``target`` is blocked at cruise height
        by something that the memory has seen is absent at band ``k``'s height (a hanging or low obstacle,
        not a full-height one). Only the first obstacle along the corridor is judged, up to the copter's
        width past its far side; known walls never count as it.

        Also, per band that is not mapped as occupied at that obstacle but unobserved there, how far [m]
        the copter, at ``height`` [m], must back off to see the band under/over the obstacle within the
        camera's vertical field of view (<= 0: it is far enough already)."""
        c, cam = self.cfg, self.camera
        others = range(1, len(c.band_centres))
        occ0, lo = frame.window(omap, 0, p, half, c.map_min_hits)
        a = np.array(_window_cell(omap, p, lo))
        top = occ0.shape[0] - 1
        b = np.array([min(max(v, 0), top) for v in _window_cell(omap, target, lo)])  # (clipped into the window)
        corridor = np.zeros(occ0.shape, np.uint8)
        width = max(1, int(round(cam.copter_width / c.map_resolution)))
        cv2.line(corridor, (int(a[1]), int(a[0])), (int(b[1]), int(b[0])), 1, thickness=width)
        corridor = corridor.astype(bool)
        blocked = occ0 & corridor
        if omap.known is not None:  # walls are full height: judge only the clutter in the corridor
            blocked &= ~self._known_window(omap, lo, occ0.shape[0], frame)
        if not blocked.any():
            return dict.fromkeys(others, False), {}
        # Only the first obstacle on the corridor counts (the next one may need another height): its
        # blocked cells up to the first gap along the corridor wider than the copter.
        br, bc = np.nonzero(blocked)  # (the blocked cells only: the same values as over the whole window)
        axis = (b - a) / max(_norm(b - a), 1e-6)
        along = (br - a[0]) * axis[0] + (bc - a[1]) * axis[1]  # [cells]
        d = np.sort(along)
        gap = np.flatnonzero(np.diff(d) > width)
        end = d[gap[0]] if len(gap) else d[-1]
        keep = along <= end + width / 2.0
        first = np.zeros_like(blocked)  # the first obstacle's cells
        first[br[keep], bc[keep]] = True
        out: dict[int, bool] = {}
        backs: dict[int, float] = {}
        near = float(d[0]) * c.map_resolution  # [m] to the obstacle's nearest cell
        eye = height + cam.camera_offset[2]
        tan_half = math.tan(math.radians(cam.vfov_deg / 2.0))
        for k in others:
            occk, _ = frame.window(omap, k, p, half, c.map_min_hits)
            if (occk & first).any():
                out[k] = False
                continue
            unseen_k, _ = frame.window(omap, k, p, half, 10**6, unseen_blocks=True)
            out[k] = not bool((unseen_k & first).any())  # the gap at that height has been observed
            if not out[k]:  # the band's edge nearest the camera's height is in view from this far
                zc = c.band_centres[k]
                edge = zc + c.band_half if zc < eye else zc - c.band_half
                backs[k] = abs(eye - edge) / tan_half + c.map_resolution - near
        return out, backs

    @staticmethod
    def _known_window(omap: ObstacleMap, lo: np.ndarray, size: int, frame: _FrameCache) -> np.ndarray:
        """The known walls in the ``size`` x ``size`` window at corner cell ``lo``, grown by one cell (the
        camera's points on a wall's faces land in the cells beside its map cells); once per frame (the
        window is the same for every band)."""
        assert omap.known is not None
        if frame.walls is not None:
            return frame.walls
        out = np.zeros((size, size), bool)
        r0, c0 = max(lo[0], 0), max(lo[1], 0)
        r1, c1 = min(lo[0] + size, omap.size), min(lo[1] + size, omap.size)
        if r1 > r0 and c1 > c0:
            out[r0 - lo[0] : r1 - lo[0], c0 - lo[1] : c1 - lo[1]] = omap.known[r0:r1, c0:c1]
        frame.walls = cv2.dilate(out.view(np.uint8), np.ones((3, 3), np.uint8)).view(bool)
        frame.walls.flags.writeable = False
        return frame.walls

    @staticmethod
    def _detour_side(path_xy: np.ndarray, p: np.ndarray) -> int:
        """+1 if the path's first leg leaves the straight line to its end to the left, -1 right, 0 straight."""
        if len(path_xy) < 3:
            return 0
        line, leg = path_xy[-1] - p, path_xy[1] - p
        cross = float(line[0] * leg[1] - line[1] * leg[0]) / max(_norm(line), 1e-6)
        return 0 if abs(cross) < 0.15 else (1 if cross > 0 else -1)

    def _band_view(
        self,
        omap: ObstacleMap,
        band: int,
        p: np.ndarray,
        half: int,
        yaw: float,
        frame: _FrameCache,
        own_seen: bool = False,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """One band's window around ``p``: occupied cells, the window's corner cell, and the cells that
        block only because they were never observed (None when ``known_space_only`` is off). Unobserved
        cells ahead inside the camera's view cone do not block: that occluded space will be seen on the
        way, and the current-frame tube check guards it; the copter's own disc is not in that cone (under a
        hanging obstacle the band above is unobserved there, and must stay blocked)."""
        c = self.cfg
        occ, lo = frame.window(omap, band, p, half, c.map_min_hits)
        if not c.known_space_only or omap.seen is None:
            return occ, lo, None
        unseen, _ = frame.window(omap, band, p, half, 10**6, unseen_blocks=True)
        if frame.cone is None:  # the same for every band: the window's centre and the yaw are
            frame.cone = self._view_cone(occ.shape[0], yaw)
        hidden = unseen & ~frame.cone
        if own_seen:  # (a band above the copter, with climb_blind)
            _, _, own, dist = self._cone_geometry(occ.shape[0])
            clutter = occ & (dist <= c.climb_blind_distance)
            if omap.known is not None:
                clutter &= ~self._known_window(omap, lo, occ.shape[0], frame)
            if not clutter.any():
                hidden &= ~own
        if c.hidden_radius and frame.grow_hidden:  # far hidden cells also close the cells near them
            far = self._far.get(occ.shape[0])
            if far is None:  # fixed per window size (the copter's cell is always the centre)
                dist = self._cone_geometry(occ.shape[0])[3]
                far = self._far[occ.shape[0]] = (
                    dist > self.camera.copter_width / 2.0 + c.hidden_radius + c.map_resolution
                )
            hidden = hidden | inflate(hidden & far, c.hidden_radius / c.map_resolution)
        return occ, lo, hidden

    def _window_index(self, size: int) -> tuple[np.ndarray, np.ndarray]:
        """Row and column index arrays (``np.mgrid``) of a ``size`` x ``size`` planning window, computed once."""
        if size not in self._index:
            rr, cc = np.mgrid[0:size, 0:size]
            self._index[size] = (rr, cc)
        return self._index[size]

    def _view_cone(self, size: int, yaw: float) -> np.ndarray:
        """The cells of a ``size`` x ``size`` window centred on the copter that lie in the camera's view
        cone at ``yaw`` [rad] and in :meth:`_cone_geometry`'s ring: the bearing test on the ring's cells
        only (the same values as on the whole window, masked by the ring), a fresh writable array."""
        ring_index = self._ring_index.get(size)
        if ring_index is None:
            bearing, ring, _, _ = self._cone_geometry(size)
            flat = np.flatnonzero(ring)
            ring_index = self._ring_index[size] = (flat, bearing.reshape(-1)[flat])
        flat, bearing = ring_index
        cone = np.zeros(size * size, bool)
        mark_in_cone(cone, flat, bearing, yaw, math.radians(self.camera.hfov_deg / 2.0))
        return cone.reshape(size, size)

    def _cone_geometry(self, size: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """For a ``size`` x ``size`` window centred on the copter's cell: each cell's bearing [rad] from it,
        whether it lies in the ring the camera sees ahead (beyond the copter's own disc, within range),
        whether it lies in that disc, and its distance [m]. Fixed per window size (the copter's cell is
        always the centre), so computed once."""
        cached = self._cones.get(size)
        if cached is None:
            c, cam = self.cfg, self.camera
            rr, cc = self._window_index(size)
            ctr = size // 2
            dy, dx = (rr - ctr) * c.map_resolution, (cc - ctr) * c.map_resolution
            dist = np.hypot(dx, dy)
            own = cam.copter_width / 2.0 + c.map_margin  # the copter's own disc is not ahead of it
            cached = self._cones[size] = (
                np.arctan2(dy, dx),
                (dist < cam.max_depth + 0.5) & (dist > own),
                dist <= own,
                dist,
            )
        return cached

    def _band_path(
        self,
        omap: ObstacleMap,
        band: int,
        p: np.ndarray,
        wp_odom: np.ndarray,
        half: int,
        radius: float,
        previous: np.ndarray | None = None,
        side: int = 0,
        require_goal: bool = False,
        yaw: float = 0.0,
        frame: _FrameCache | None = None,
        squeeze: bool = True,
        climb: bool = False,
        observed: bool = False,
    ) -> np.ndarray | None:
        """Waypoints ``(K, 2)`` [m] of the map path from ``p`` toward ``wp_odom`` in one height band, or None.

        A still collision-free ``previous`` path is kept (from its next vertex on), so that the detour
        does not flip sides between frames. With ``squeeze`` a start inside the margin (but outside the
        copter's radius) may still plan out; without it (a band the copter would change height into, in
        place) the start must be clear with the full margin. With ``climb`` (a band above the copter) and
        ``climb_blind``, the copter's own disc counts as observed in it (its camera cannot look straight
        up) unless an obstacle is mapped in it within ``climb_blind_distance``. With ``observed`` (and not
        ``squeeze``) every cell of the copter's disc must be observed in the band, not only its centre."""
        c, cam = self.cfg, self.camera
        frame = frame if frame is not None else _FrameCache()
        view = frame.views.get(band)
        if view is None:  # (climb is the same for every call of one band in one frame)
            view = frame.views[band] = self._band_view(omap, band, p, half, yaw, frame, climb and c.climb_blind)
        occ, lo, hidden = view
        grid = frame.inflated(band, occ, radius, hidden)
        start = _window_cell(omap, p, lo)
        origin: tuple[int, ...] | None = None
        if not squeeze and observed and hidden is not None:
            dist = self._cone_geometry(occ.shape[0])[3]
            if (hidden & (dist <= cam.copter_width / 2.0)).any():
                return None  # a height change in place sweeps the copter's disc: all of it observed in the band
        if grid[start]:
            if not squeeze:
                return None
            grid = frame.inflated(band, occ, (cam.copter_width / 2.0 + c.min_margin) / c.map_resolution)  # squeeze
            if grid[start]:
                # Inside even the copter's own radius of a mapped obstacle (e.g. beside a known wall,
                # whose map cells are wider than the wall): plan out from the nearest free cell.
                escape = self._nearest_free(grid, start, c.escape_radius / c.map_resolution)
                if escape is None:
                    return None
                origin, start = start, escape
        found = self._band_path_from(omap, grid, start, wp_odom, lo, previous, side, require_goal, frame)
        if found is None or origin is None:
            return found
        return np.vstack([omap.to_xy(np.asarray(origin) + lo), found])  # out of the inflation first

    def _band_path_from(
        self,
        omap: ObstacleMap,
        grid: np.ndarray,
        start: tuple[int, ...],
        wp_odom: np.ndarray,
        lo: np.ndarray,
        previous: np.ndarray | None,
        side: int,
        require_goal: bool,
        frame: _FrameCache,
    ) -> np.ndarray | None:
        """:meth:`_band_path` from a free ``start`` cell of the window ``grid`` (corner cell ``lo``)."""
        wanted = _window_cell(omap, wp_odom, lo)
        key = (id(grid), wanted, start)  # grids live as long as the frame
        if key not in frame.goals:
            frame.goals[key] = self._window_goal(grid, wanted, start)
        goal_cell = frame.goals[key]
        if goal_cell is None:
            return None
        if require_goal:
            top = grid.shape[0] - 1
            wr, wc = min(max(int(wanted[0]), 0), top), min(max(int(wanted[1]), 0), top)
            if math.hypot(goal_cell[0] - wr, goal_cell[1] - wc) > 1.5:
                return None  # the target itself is blocked in this band
        if previous is not None and len(previous) >= 2:
            inner = (omap.to_cell(previous[1:-1]) - lo).tolist() if len(previous) > 2 else []
            rest = [(r, k) for r, k in inner if 0 <= r < grid.shape[0] and 0 <= k < grid.shape[1]]
            while rest and math.hypot(rest[0][0] - start[0], rest[0][1] - start[1]) <= 2:  # vertices reached
                rest.pop(0)
            if rest:
                chain = [start, *rest, goal_cell]
                if all(gridsearch.line_of_sight(grid, a, b) for a, b in zip(chain[:-1], chain[1:])):
                    return omap.to_xy(np.asarray(chain) + lo)
        if gridsearch.line_of_sight(grid, start, goal_cell):
            cells = [start, goal_cell]
        elif not frame.connected(grid, start, goal_cell):
            return None  # what both searches below would return, without expanding the start's region
        else:
            found = None
            if side:
                # Keep detouring on the committed side: close the other half-plane beyond the copter.
                rr, cc = self._window_index(grid.shape[0])
                lr, lc = goal_cell[0] - start[0], goal_cell[1] - start[1]
                cross = lc * (rr - start[0]) - lr * (cc - start[1])  # > 0: left of start -> goal (x=col, y=row)
                along = lc * (cc - start[1]) + lr * (rr - start[0])
                wrong = (np.sign(cross) == -side) & (along > 0) & (np.abs(cross) > 2 * np.hypot(lr, lc))
                found = gridsearch.astar(grid | wrong, start, goal_cell)
            if found is None:
                found = gridsearch.astar(grid, start, goal_cell)
            if found is None:
                return None
            cells = gridsearch.simplify_path(grid, found)
        return omap.to_xy(np.asarray(cells) + lo)

    def _layered_leg(
        self,
        omap: ObstacleMap,
        p: np.ndarray,
        height: float,
        targets: list[np.ndarray],
        half: int,
        memory: ExpertMemory,
        frame: _FrameCache,
    ) -> tuple[int, np.ndarray] | None:
        """:meth:`_layered_path` toward the first of ``targets`` it reaches, with ``map_margin`` and then
        ``min_margin`` (recorded as ``memory.margin``)."""
        c = self.cfg
        for target, margin in itertools.product(targets, dict.fromkeys((c.map_margin, c.min_margin))):
            leg = self._layered_path(omap, p, height, target, half, margin, memory, frame)
            if leg is not None:
                memory.margin = margin
                return leg
        return None

    def _layered_path(
        self,
        omap: ObstacleMap,
        p: np.ndarray,
        height: float,
        target: np.ndarray,
        half: int,
        margin: float,
        memory: ExpertMemory,
        frame: _FrameCache,
    ) -> tuple[int, np.ndarray] | None:
        """The first leg of a path toward ``target`` [m] across the bands (``layered_bands``): the band to fly
        in now and its waypoints ``(K, 2)`` [m] up to the cell where the height changes next (from ``p``
        itself when the height changes first, followed by the path on in the new band), or None when no
        such path reaches the target cell (within 1.5 cells, as ``require_goal``) or when the path found
        stays in the copter's own band (that band's own search decides on those: such a path differs from
        it only by its goal cell, the nearest cell free in any band instead of in this one).

        Every band is one layer of :func:`gridsearch.layered_astar`, the bands ordered by height: its
        cells blocked as in :meth:`_band_path` (mapped obstacles grown by the copter's radius plus
        ``margin`` [m], unobserved cells out of the view cone), and the height may change at a cell whose
        copter-sized disc has been observed in both bands (at the copter's own cell, the rule of a height
        change in place: the band's hidden cells, with ``climb_blind``)."""
        c, cam = self.cfg, self.camera
        res = c.map_resolution
        order = np.argsort(np.asarray(c.band_centres), kind="stable")  # layer -> band
        radius = (cam.copter_width / 2.0 + margin) / res
        disc = self._cone_geometry(2 * half + 1)[3] <= cam.copter_width / 2.0
        blocked, transit = [], []
        lo, start = np.zeros(2, int), (0, 0)  # (the window's corner and the copter's cell: the same in every band)
        for k in order.tolist():
            view = frame.views.get(k)
            if view is None:
                climb = bool(k) and c.band_centres[k] > height
                view = frame.views[k] = self._band_view(omap, k, p, half, memory.yaw, frame, climb and c.climb_blind)
            occ, lo, hidden = view
            start = _window_cell(omap, p, lo)
            through = frame.transits.get(k)
            if through is None:  # (the same for every target and margin of the frame)
                unseen, _ = frame.window(omap, k, p, half, 10**6, unseen_blocks=True)
                through = frame.transits[k] = ~inflate(unseen, cam.copter_width / 2.0 / res)
                through[start] = hidden is None or not (hidden & disc).any()
            blocked.append(frame.inflated(k, occ, radius, hidden))
            transit.append(through)
        occ3, transit3 = np.stack(blocked), np.stack(transit)
        layer0 = int(np.flatnonzero(order == memory.band)[0])
        if occ3[(layer0, *start)]:
            return None
        wanted = _window_cell(omap, target, lo)
        goal = self._window_goal(occ3.all(axis=0), wanted, start)
        top = occ3.shape[1] - 1
        if (
            goal is None
            or math.hypot(goal[0] - min(max(wanted[0], 0), top), goal[1] - min(max(wanted[1], 0), top)) > 1.5
        ):
            return None
        centres = np.asarray(c.band_centres)[order]
        climb = np.abs(np.diff(centres)) / res * c.layered_climb_cost
        nodes = gridsearch.layered_astar(occ3, transit3, (layer0, *start), goal, climb)
        if nodes is None:
            return None
        legs = [list(g) for _, g in itertools.groupby(nodes, key=lambda n: n[0])]
        if len(legs) == 1:
            return None  # a path in the copter's own band alone: the band's own search decides on those
        while len(legs) > 1 and len(legs[0]) == 1:  # the height changes here first: to the band it flies on in
            legs.pop(0)
        layer = legs[0][0][0]
        cells = [(r, col) for _, r, col in legs[0]]
        if len(cells) > 2:
            cells = gridsearch.simplify_path(occ3[layer], cells)
        xy = omap.to_xy(np.asarray(cells) + lo)
        xy[0] = p
        return int(order[layer]), xy

    @staticmethod
    def _nearest_free(grid: np.ndarray, cell: tuple[int, ...], radius: float) -> tuple[int, int] | None:
        """The free cell of ``grid`` nearest to ``cell`` within ``radius`` [cells], or None."""
        r = int(math.ceil(radius))
        r0, c0 = max(0, cell[0] - r), max(0, cell[1] - r)
        found = nearest_free(grid[r0 : cell[0] + r + 1, c0 : cell[1] + r + 1], (cell[0] - r0, cell[1] - c0))
        if found is None or (found[0] + r0 - cell[0]) ** 2 + (found[1] + c0 - cell[1]) ** 2 > radius**2:
            return None
        return found[0] + r0, found[1] + c0

    @staticmethod
    def _window_goal(
        grid: np.ndarray, goal: tuple[int, int] | np.ndarray, start: tuple[int, int]
    ) -> tuple[int, int] | None:
        """The goal cell clipped into the window, or the free cell nearest to it."""
        n = grid.shape[0]
        g = [float(goal[0]), float(goal[1])]  # (Python floats: the same arithmetic as numpy's, per element)
        s = [float(start[0]), float(start[1])]
        if not all(0 <= v < n for v in g):
            # Walk back along the segment until inside the window.
            d = [g[0] - s[0], g[1] - s[1]]
            t = min(((n - 1 - s[i]) / d[i]) if d[i] > 0 else ((-s[i]) / d[i]) if d[i] < 0 else 1.0 for i in range(2))
            t = max(0.0, min(1.0, t))
            g = [s[0] + t * d[0], s[1] + t * d[1]]
        gi = (min(max(round(g[0]), 0), n - 1), min(max(round(g[1]), 0), n - 1))  # round: half to even, as np.rint
        if not grid[gi]:
            return gi
        return nearest_free(grid, gi)

    def tube_clearance(
        self, points: np.ndarray, direction: np.ndarray, length: float, margin: float | None = None
    ) -> float:
        """Distance [m] along ``direction`` to the first obstacle point inside the copter's swept tube
        (elliptic cross-section: half width and half height plus ``tube_margin``), ``length`` if none.

        ``points``: ``(N, 3)`` obstacle points in the camera frame [m] (pixels nearer than max_depth).
        """
        return self._tube_first_hit(points, np.zeros(3), direction, length, margin)

    def _tube_first_hit(
        self, points: np.ndarray, start: np.ndarray, direction: np.ndarray, length: float, margin: float | None
    ) -> float:
        """:meth:`tube_clearance` of ``points - start`` (compiled: one pass, no copies)."""
        d = np.asarray(direction, float)
        n = _norm(d)
        if n < 1e-9 or len(points) == 0:
            return length
        u = d / n
        horiz = np.array([-u[1], u[0], 0.0])
        hn = _norm(horiz)
        horiz = horiz / hn if hn > 1e-9 else np.array([0.0, 1.0, 0.0])
        (u0, u1, u2), (h0, h1, h2) = u.tolist(), horiz.tolist()
        vert = np.array([u1 * h2 - u2 * h1, u2 * h0 - u0 * h2, u0 * h1 - u1 * h0])  # u x horiz, as np.cross
        m = self.cfg.tube_margin if margin is None else margin
        rw = self.camera.copter_width / 2.0 + m
        rh = self.camera.copter_height / 2.0 + m
        pts = np.ascontiguousarray(points, dtype=float)
        return float(tube_first_hit(pts, start, u, horiz, vert, rw, rh, length))

    def path_clearance(
        self, points: np.ndarray, vertices: np.ndarray, length: float, margin: float | None = None
    ) -> float:
        """Distance [m] along the polyline from the copter (the origin) through ``vertices`` ``(M, 3)``
        [m] to the first obstacle point inside the copter's swept tube (as :meth:`tube_clearance`, segment
        by segment), ``length`` if none within ``length`` of the polyline (nor before its last vertex).

        ``points``: ``(N, 3)`` obstacle points in the same frame [m]."""
        start, travelled = np.zeros(3), 0.0
        for v in np.asarray(vertices, float):
            seg = v - start
            n = _norm(seg)
            if n < 1e-9:
                continue
            run = min(n, length - travelled)
            hit = self._tube_first_hit(points, start, seg, run, margin)
            if hit < run:
                return travelled + hit
            travelled += run
            if travelled >= length:
                break
            start = v
        return length

    def _speed_factor(self, clearance: float) -> float:
        c = self.cfg
        return min(1.0, max(0.15, (clearance - c.stop_clearance) / (c.slow_clearance - c.stop_clearance)))

    def _hold_height(self, memory: ExpertMemory, height: float, climb: float) -> float:
        """Keep a climb/descent around an obstacle for a while after the obstacle leaves the view, so the
        copter does not return to cruise height while still under or over it. Returns the climb [m]."""
        c = self.cfg
        if abs(climb) > 0.15:
            memory.hold_height, memory.hold_frames = height + climb, c.height_hold_frames
            return climb
        if memory.hold_frames > 0 and memory.hold_height is not None:
            memory.hold_frames -= 1
            return memory.hold_height - height
        return climb

    def _command(self, direction: np.ndarray, speed: float, wp_bearing: float, height: float) -> np.ndarray:
        """Set-points [-1, 1]^4 to fly along yaw-frame ``direction`` at ``speed`` (fraction of max_speed)."""
        c, cam = self.cfg, self.camera
        d = np.asarray(direction, float)
        horiz = math.hypot(d[0], d[1])
        bearing = math.atan2(d[1], d[0]) if horiz > 1e-6 else 0.0
        norm = max(_norm(d), 1e-6)
        fwd = speed * max(0.0, math.cos(bearing)) * horiz / norm
        left = speed * c.lateral_fraction * math.sin(bearing) * horiz / norm
        # Vertical: the path's climb, plus a pull back inside [min_height, max_height].
        up = speed * d[2] / norm * cam.max_speed
        target_h = min(max(height + d[2], c.min_height), c.max_height)
        up = (
            up + c.vertical_gain * (target_h - height - d[2])
            if abs(d[2]) > 1e-6
            else c.vertical_gain * (target_h - height)
        )
        yaw = c.yaw_gain * ((1.0 - c.route_weight) * bearing + c.route_weight * _wrap(wp_bearing))
        return np.clip(np.array([fwd, left, up / cam.max_speed, yaw / cam.max_yaw_rate], dtype=np.float32), -1, 1)

    def _map_brake(self, depth: np.ndarray, bearing: float, height: float, memory: ExpertMemory) -> np.ndarray:
        """:meth:`_brake_and_turn` for the mapping planner: counts the frames it has been stuck and holds
        the height it started braking at (hovering in place must not creep into an obstacle above)."""
        memory.stuck += 1
        if memory.brake_height is None:
            memory.brake_height = height
        action = self._brake_and_turn(depth, bearing, height, memory)
        c = self.cfg
        target = min(max(memory.brake_height, c.min_height), c.max_height)
        action[2] = np.clip(c.vertical_gain * (target - height) / self.camera.max_speed, -1.0, 1.0)
        return action

    def _look(self, wp: np.ndarray, height: float, memory: ExpertMemory) -> np.ndarray:
        """Change height in place to ``memory.look_height`` [m], the camera turned toward the waypoint ``wp``
        (yaw frame [m]): the set-points of one frame of a look."""
        c, cam = self.cfg, self.camera
        memory.look_frames += 1
        assert memory.look_height is not None
        up = c.vertical_gain * (memory.look_height - height) / cam.max_speed
        yaw = c.yaw_gain * math.atan2(float(wp[1]), float(wp[0])) / cam.max_yaw_rate
        return np.clip(np.array([0.0, 0.0, up, yaw], dtype=np.float32), -1.0, 1.0)

    def _peek_at(
        self,
        omap: ObstacleMap,
        band: int,
        path_xy: np.ndarray,
        p: np.ndarray,
        grown: _FrameCache,
        plain: _FrameCache,
    ) -> np.ndarray | None:
        """Where to look before flying ``path_xy`` ``(K, 2)`` [m] (odometry) of ``band``, which only the
        unobserved cells grown by ``hidden_radius`` block: the unobserved cell nearest the first point of the
        path that the growth closes (the path's end when none does); None without both frames' views."""
        c = self.cfg
        views = grown.views.get(band), plain.views.get(band)
        if views[0] is None or views[1] is None or views[0][2] is None or views[1][2] is None:
            return None
        lo, hidden = views[1][1], views[1][2]
        closed = views[0][2] & ~hidden
        top = hidden.shape[0]
        assert c.hidden_radius is not None  # (only hidden_radius closes cells the plain view leaves open)
        reach = int(math.ceil(c.hidden_radius / c.map_resolution)) + 1  # [cells] around a closed path cell
        pts = np.vstack([p[None], path_xy])
        for a, b in zip(pts[:-1], pts[1:]):
            n = max(1, int(math.ceil(_norm(b - a) / c.map_resolution)))
            for t in np.linspace(0.0, 1.0, n + 1):
                r, k = _window_cell(omap, a + t * (b - a), lo)
                if not (0 <= r < top and 0 <= k < top) or not closed[r, k]:
                    continue
                r0, k0 = max(r - reach, 0), max(k - reach, 0)
                near = np.argwhere(hidden[r0 : r + reach + 1, k0 : k + reach + 1])
                if not len(near):
                    return a + t * (b - a)
                best = near[np.argmin(np.hypot(near[:, 0] + r0 - r, near[:, 1] + k0 - k))]
                return omap.to_xy(np.asarray(best) + np.array([r0, k0]) + lo)
        return pts[-1]

    def _peek(self, toward: np.ndarray, height: float, memory: ExpertMemory) -> np.ndarray:
        """Brake and turn in place toward ``toward`` (odometry offset from the copter [m]) at the current
        height: the set-points of one frame of a peek at unobserved cells beside the path."""
        c, cam = self.cfg, self.camera
        bearing = _wrap(math.atan2(float(toward[1]), float(toward[0])) - memory.yaw)
        return np.clip(np.array([0.0, 0.0, 0.0, c.yaw_gain * bearing / cam.max_yaw_rate], np.float32), -1.0, 1.0)

    def _retreat(self, p: np.ndarray, height: float, memory: ExpertMemory) -> np.ndarray | None:
        """Retreat along the own flown trail (known free space: the world is static), eating it up, without
        turning; None once ``backtrack_left`` is used up (the plan then starts afresh from there)."""
        c, cam = self.cfg, self.camera
        trail, reach = memory.trail, 2.0 * c.map_resolution
        in_place = c.retreat_heights_in_place
        while len(trail) > 1 and math.dist(trail[-1][:2], p) < reach:
            if in_place and abs(trail[-1][2] - height) > c.height_tolerance:
                # Where the height changed on the way here: change it back in place, before flying on.
                up = c.vertical_gain * (trail[-1][2] - height) / cam.max_speed
                return np.clip(np.array([0.0, 0.0, up, 0.0], dtype=np.float32), -1.0, 1.0)
            memory.backtrack_left -= math.dist(trail[-1][:2], trail[-2][:2])
            trail.pop()
        if memory.backtrack_left <= 0.0 or len(trail) <= 1:
            memory.backtrack_left, memory.path, memory.side, memory.turn = 0.0, None, 0, 0.0
            memory.brake_height = None
            return None
        # Steer at the trail point a little further back (the trail is sampled every map cell).
        k, acc = len(trail) - 1, 0.0
        while k > 0 and acc + math.dist(trail[k][:2], trail[k - 1][:2]) <= _RETREAT_LOOKAHEAD:
            acc += math.dist(trail[k][:2], trail[k - 1][:2])
            k -= 1
        if math.dist(trail[k][:2], p) < reach:  # the trail loops back past the copter: its next point
            k = len(trail) - 1
        hold = None
        if in_place:  # fly at the current height up to the first trail point at another height
            for j in range(len(trail) - 1, k - 1, -1):
                if abs(trail[j][2] - height) > c.height_tolerance:
                    k, hold = j, height
                    break
        tx, ty, th = trail[k]
        th = th if hold is None else hold
        d = np.array([tx - p[0], ty - p[1]])
        dist = _norm(d)
        d_yaw = rotate_z(d, -memory.yaw) / max(dist, 1e-6)
        speed = c.backtrack_speed * min(1.0, max(0.5, dist / _RETREAT_LOOKAHEAD))
        up = c.vertical_gain * (th - height) / cam.max_speed
        return np.clip(np.array([speed * d_yaw[0], speed * d_yaw[1], up, 0.0], dtype=np.float32), -1.0, 1.0)

    def _brake_and_turn(self, depth: np.ndarray, wp_bearing: float, height: float, memory: ExpertMemory) -> np.ndarray:
        """No free rectangle: stop, back off if something is very near, and turn toward the open side
        (keeping the chosen side until a plan succeeds, so it does not dither)."""
        cam, c = self.camera, self.cfg
        half = depth.shape[1] // 2
        left_open, right_open = float(depth[:, :half].mean()), float(depth[:, half:].mean())
        if memory.turn != 0.0:
            turn = memory.turn
        elif abs(wp_bearing) > math.radians(cam.hfov_deg / 2.0):
            turn = math.copysign(1.0, wp_bearing)
        else:
            turn = 1.0 if left_open >= right_open else -1.0
        memory.turn = turn
        back = 0.0  # never back off blind: nothing behind the copter is seen
        up = c.vertical_gain * (min(max(height, c.min_height), c.max_height) - height) / cam.max_speed
        return np.clip(np.array([back, 0.0, up, 0.6 * turn], dtype=np.float32), -1, 1)
