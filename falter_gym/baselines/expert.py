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

import math
from dataclasses import dataclass, field
from typing import Any

import cv2
import numpy as np

from falter_gym.config import build, load_yaml, param, resolve_preset
from falter_gym.envs.sensor import depth_to_metres
from falter_gym.perception import remove_small_blobs
from falter_gym.planning import (
    KalmanState,
    binary_depth,
    camera_to_pixel,
    cubic_interpolate,
    filter_step,
    find_safe_area,
    pixel_to_camera,
    plan_path_3d,
)

# Indices of the env's state vector (falter_gym.envs.falter_env.STATE_FIELDS).
_WP, _GOAL, _VEL, _HEIGHT = slice(0, 3), slice(3, 6), slice(6, 9), 10


@dataclass(frozen=True)
class ExpertConfig:
    """Parameters of the FALTER expert (``configs/expert/*.yaml``)."""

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
    min_height: float = param(0.5, "never command below this height [m]", low=0.2)
    max_height: float = param(2.5, "never command above this height [m]", low=0.5)
    goal_approach: float = param(1.5, "inside this goal distance fly straight at a visible goal [m]", low=0.0)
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
    data = load_yaml(resolve_preset(name_or_path, "expert"))
    data.update(overrides)
    return build(ExpertConfig, data, prefix="expert.")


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
        self._memory: list[ExpertMemory] = []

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
        return cls(camera, config)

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
        memory = list(state) if state is not None else [ExpertMemory() for _ in range(n)]
        if len(memory) != n:
            memory = [ExpertMemory() for _ in range(n)]
        if episode_start is not None:
            for i, start in enumerate(np.asarray(episode_start, dtype=bool).reshape(-1)[:n]):
                if start:
                    memory[i] = ExpertMemory()
        actions = np.stack([self.plan(depth[i], vec[i], memory[i]).action for i in range(n)])
        return (actions[0] if single else actions), tuple(memory)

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
        """One planner frame: ``depth_u8`` (1, H, W) or (H, W) uint8, ``state`` (11,) -> action in [-1, 1]^4."""
        c, cam = self.cfg, self.camera
        depth = depth_to_metres(np.asarray(depth_u8).reshape(cam.height, cam.width), cam.min_depth, cam.max_depth)
        if self.plan_wh != (cam.width, cam.height):
            depth = cv2.resize(depth, self.plan_wh, interpolation=cv2.INTER_NEAREST)
        wp, goal, height = state[_WP], state[_GOAL], float(state[_HEIGHT])
        wp_bearing = math.atan2(float(wp[1]), float(wp[0]))
        goal_dist = float(np.hypot(goal[0], goal[1]))
        min_area = int(round(c.min_blob_area * depth.size))

        # Close to a visible goal with free space up to it: fly straight at it.
        if goal_dist < c.goal_approach:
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

        turn_limit = math.radians(c.turn_in_place_deg)
        raw = depth_to_metres(np.asarray(depth_u8).reshape(cam.height, cam.width), cam.min_depth, cam.max_depth)
        points = self.rays * raw[..., None]
        points = points[raw < cam.max_depth - 1e-3]
        wp_dist = float(np.linalg.norm(wp))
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
        for far in c.far_levels:
            binary = remove_small_blobs(binary_depth(depth, far_m=far, near_m=cam.min_depth), min_area)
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

    def tube_clearance(self, points: np.ndarray, direction: np.ndarray, length: float) -> float:
        """Distance [m] along ``direction`` to the first obstacle point inside the copter's swept tube
        (elliptic cross-section: half width and half height plus ``tube_margin``), ``length`` if none.

        ``points``: ``(N, 3)`` obstacle points in the camera frame [m] (pixels nearer than max_depth).
        """
        d = np.asarray(direction, float)
        n = float(np.linalg.norm(d))
        if n < 1e-9 or len(points) == 0:
            return length
        u = d / n
        along = points @ u
        lateral = points - along[:, None] * u
        horiz = np.array([-u[1], u[0], 0.0])
        hn = float(np.linalg.norm(horiz))
        horiz = horiz / hn if hn > 1e-9 else np.array([0.0, 1.0, 0.0])
        vert = np.cross(u, horiz)
        rw = self.camera.copter_width / 2.0 + self.cfg.tube_margin
        rh = self.camera.copter_height / 2.0 + self.cfg.tube_margin
        inside = ((lateral @ horiz) / rw) ** 2 + ((lateral @ vert) / rh) ** 2 < 1.0
        hits = along[inside & (along > 0.0) & (along < length)]
        return float(hits.min()) if len(hits) else length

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
        norm = max(float(np.linalg.norm(d)), 1e-6)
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
        back = -0.3 if float(depth.min()) <= cam.min_depth + 0.05 else 0.0
        up = c.vertical_gain * (min(max(height, c.min_height), c.max_height) - height) / cam.max_speed
        return np.clip(np.array([back, 0.0, up, 0.6 * turn], dtype=np.float32), -1, 1)
