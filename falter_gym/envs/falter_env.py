"""The FALTER depth-camera navigation environment."""

from __future__ import annotations

import copy
import dataclasses
import math
import os
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, SupportsIndex

import cv2
import gymnasium as gym
import numpy as np
import pybullet as pb
from gymnasium import spaces
from gymnasium.utils import seeding

from falter_gym.envs.config import EnvConfig, load_env_config
from falter_gym.envs.generation import (
    Steps,
    generate_corridor_steps,
    generate_rooms_steps,
    run_steps,
    world_from_png,
    world_from_text,
)
from falter_gym.envs.quadrotor import Kinematics, Quadrotor
from falter_gym.envs.route import Route
from falter_gym.envs.scene import LABEL_NONE, Scene
from falter_gym.envs.sensor import DepthSensor, RayCastBackend, TinyRendererBackend, clamp_depth
from falter_gym.envs.vehicle import load_vehicle
from falter_gym.envs.world import World

#: Names of the ``state`` vector's entries, index by index.
STATE_FIELDS: tuple[str, ...] = (
    "waypoint_forward",
    "waypoint_left",
    "waypoint_up",
    "goal_forward",
    "goal_left",
    "goal_up",
    "velocity_forward",
    "velocity_left",
    "velocity_up",
    "yaw_rate",
    "height",
    "yaw_sin",
    "yaw_cos",
    "roll",
    "pitch",
)
_STATE_LIMITS = np.array([100.0] * 6 + [20.0] * 3 + [50.0, 20.0, 1.0, 1.0, 3.15, 3.15], dtype=np.float32)
_STATE_LOW = -_STATE_LIMITS


def _world_seed_of(seed: int) -> int:
    """The world seed ``reset(seed=seed)`` draws: the first draw of the ``np_random`` the seed makes."""
    return int(seeding.np_random(seed)[0].integers(2**31))


class _PreparedWorld:
    """The generation of the world of world seed ``seed`` (for a reset with seed ``request``), advanced a
    step at a time."""

    def __init__(self, request: int | None, seed: int, steps: Steps[World]) -> None:
        self.request = request
        self.seed = seed
        self._steps: Steps[World] | None = steps
        self._world: World | None = None

    def step(self) -> bool:
        """One step of the generation; True while steps remain."""
        if self._steps is None:
            return False
        try:
            next(self._steps)
            return True
        except StopIteration as done:
            self._world, self._steps = done.value, None
            return False

    def finish(self) -> World:
        """The world, after running the steps that remain."""
        if self._steps is not None:
            self._world, self._steps = run_steps(self._steps), None
        assert self._world is not None
        return self._world


class InfoVector(np.ndarray):
    """The type of ``info["position"]`` and ``info["velocity"]``: a float64 ``(3,)`` ndarray in every
    respect, except that it pickles as its three floats and unpickles as a plain ``np.ndarray`` (equal
    values, dtype and shape). ``SubprocVecEnv`` pickles every step's info in the worker and unpickles it
    in the main process; numpy's own pickle of a small array (reconstructor, dtype, state) costs about
    three times as much as the rest of the info together."""

    def __reduce_ex__(self, protocol: SupportsIndex) -> tuple[Any, ...]:
        if self.ndim == 1 and self.dtype == np.float64:
            return np.array, (self.tolist(),)
        return np.asarray(self).__reduce_ex__(protocol)  # e.g. a float32 copy: numpy's pickle, plain array


def _info_vector(values: np.ndarray) -> InfoVector:
    """A fresh :class:`InfoVector` copy of ``values``."""
    return np.array(values, dtype=np.float64).view(InfoVector)


@dataclass(frozen=True)
class GroundTruthFrame:
    """What :meth:`FalterEnv.ground_truth` renders from the Kinect's pose (all ``(H, W)`` =
    ``(rgb_height, rgb_width)``, row 0 at the top, same pixel grid in every array).

    Attributes:
        rgb: ``(H, W, 3)`` uint8 colour image (TinyRenderer, obstacles in their world colours).
        depth_m: clamped z-depth [m] of the same render, as the Kinect model clamps it ([0.9, 3.0] m).
        labels: int32 segmentation: clutter obstacle id (>= 0, ``World.obstacles``), ``LABEL_WALL``
            (-1) or ``LABEL_NONE`` (-2: floor, ceiling, the copter, nothing within ``max_range``).
    """

    rgb: np.ndarray
    depth_m: np.ndarray
    labels: np.ndarray


class FalterEnv(gym.Env):
    """
    ## Description

    A quadrocopter (MikroKopter L3-ME carrying a Kinect, the FALTER platform of the thesis) flies
    through an indoor world using a forward-looking depth camera. The world is a procedurally generated
    multi-room floor (`falter_gym/Rooms-v0`), a cluttered corridor (`falter_gym/Corridor-v0`), or a
    custom world loaded from a text map or PNG floor plan (`scenario="map"`). The floor map (walls and
    doors, no clutter) is known: the env plans a long-term 2D A* route on it (thesis ch. 8) and feeds
    the next route waypoint to the agent. Clutter (boxes, pillars, tables, hanging and low obstacles)
    is seen only through depth. Physics: pybullet rigid body at `physics_hz` (240 Hz) with four rotor
    thrusts, motor lag and rotor drag torque, flown by a cascaded controller; one agent step and one
    depth frame every `physics_hz / agent_hz` physics steps (15 Hz).

    ## Action Space

    `Box(-1, 1, (4,), float32)`, set-points for the cascaded controller:

    | Num | Action                                   | Scaled by      | Unit  |
    |-----|------------------------------------------|----------------|-------|
    | 0   | forward velocity (body frame, yaw only)  | `max_speed`    | m/s   |
    | 1   | leftward velocity                        | `max_speed`    | m/s   |
    | 2   | upward velocity                          | `max_speed`    | m/s   |
    | 3   | yaw rate (counter-clockwise)             | `max_yaw_rate` | rad/s |

    Values outside [-1, 1] are clipped with a warning; NaN or infinite values raise `ValueError`.

    ## Observation Space

    `Dict`:
    - `depth`: `Box(0, 255, (1, H, W), uint8)`, the Kinect z-depth clamped to [0.9, 3.0] m, linear:
      `u8 = round(255 (d - 0.9) / 2.1)`; `falter_gym.depth_to_metres` converts back. Row 0 is the top.
    - `state`: `Box(float32, (15,))`; vectors in the copter's yaw frame (x forward, y left, z up):

    | Index | Observation                               | Unit  |
    |-------|-------------------------------------------|-------|
    | 0-2   | vector to the route waypoint (fwd, left, up) | m  |
    | 3-5   | vector to the goal (fwd, left, up)        | m     |
    | 6-8   | velocity (fwd, left, up)                  | m/s   |
    | 9     | yaw rate                                  | rad/s |
    | 10    | height above the floor                    | m     |
    | 11-12 | sin, cos of the world yaw (compass/IMU heading) | - |
    | 13-14 | roll, pitch (IMU attitude, ZYX Euler angles)    | rad |

    ## Rewards

    Per step: `progress * (d_prev - d_now) + time`, where `d` is the remaining route distance to the goal
    (route length ahead of the copter's projection on the route plus its distance from the route);
    plus `collision` on the step that collides and `success` on the step that reaches the goal.
    Defaults: progress 1.0 per m, time -0.01, collision -10, success +10.

    ## Episode End

    Terminated on any contact of the copter with the world (`info["collision"]`; the copter's centre
    never passes a wall: physics stops on the first contact) or when the horizontal distance to the goal
    drops below `goal_radius` (`info["is_success"]`). Truncated at `max_episode_steps` (registered:
    Rooms-v0 1500 steps = 100 s, Corridor-v0 900 steps = 60 s).

    ## Starting State

    Hovering at rest at the world's start (1.5 m above the floor), facing the first route leg
    +/- `world.start_yaw_jitter_deg`. `reset(seed=s)` fixes the world and all episode randomness.

    Most of a `reset()` is generating the new world. A process with time to spare can generate it in
    advance: `env.unwrapped.prepare_world_step(seed)` does a short step of generating the world of the
    next `reset(seed=seed)` (or of the next reset without a seed), and the reset then only builds it
    (the same world; `GroupedSubprocVecEnv` does this while its processes wait).

    ## Info

    `is_success`, `collision`, `path_length` (flown so far, m), `shortest_path_length` (2D A* on the true
    occupancy inflated by the guard radius, m), `position` (m), `yaw` (rad), `velocity` (m/s),
    `route_remaining` (m), `progress` (m along the route), `world_seed`. `position` and `velocity` are
    float64 `(3,)` arrays (`InfoVector`, an ndarray subclass that pickles cheaply: it crosses
    `SubprocVecEnv`'s pipe every step).

    ## Ground truth for perception

    With `rgb_segmentation=True` (off by default: it creates visual shapes and one body per obstacle),
    `env.unwrapped.ground_truth()` renders a `GroundTruthFrame` (RGB, clamped depth [m], per-pixel
    obstacle id) at `rgb_width` x `rgb_height` from the pose of the last depth frame. Obstacle colours
    (`World.obstacles[i].color`) come from the world RNG, so they are fixed by the seed.

    ## Arguments

    ```python
    gym.make("falter_gym/Rooms-v0", render_mode=None, config="default", **overrides)
    ```
    `config`: a preset of `configs/env/` (`easy`, `default`, `hard`) or a YAML path; `overrides`: any
    `EnvConfig` field, nested as dicts (`sensor={"width": 80, "height": 60}`). Unknown keys or invalid
    values raise `ConfigError` (a `ValueError`) naming the field and the allowed values.
    `render_mode`: `"rgb_array"` (chase camera with a top-down map inset) or `"human"` (pybullet GUI).
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 15}

    def __init__(self, render_mode: str | None = None, config: str | None = "default", **overrides: Any) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode {render_mode!r} not allowed; allowed values: None, human, rgb_array")
        if render_mode == "human" and sys.platform.startswith("linux") and not os.environ.get("DISPLAY"):
            raise gym.error.Error(
                "render_mode='human' opens the pybullet GUI and needs an X display (DISPLAY is "
                "unset); use render_mode='rgb_array' on a headless machine"
            )
        self._init_args = {"render_mode": render_mode, "config": config, **overrides}
        self.cfg: EnvConfig = load_env_config(config, **overrides)
        self.render_mode = render_mode
        self.vehicle = load_vehicle(self.cfg.vehicle)
        s = self.cfg.sensor
        self.observation_space = spaces.Dict(
            {
                "depth": spaces.Box(0, 255, (1, s.height, s.width), dtype=np.uint8),
                "state": spaces.Box(-_STATE_LIMITS, _STATE_LIMITS, dtype=np.float32),
            }
        )
        self.action_space = spaces.Box(-1.0, 1.0, (4,), dtype=np.float32)
        self.n_substeps = self.cfg.physics_hz // self.cfg.agent_hz
        self.dt = 1.0 / self.cfg.agent_hz
        self.client = pb.connect(pb.GUI if render_mode == "human" else pb.DIRECT)
        self._set_physics()
        # Visual shapes only where something renders them (the ray-cast backend and physics need none).
        visuals = render_mode is not None or self.cfg.depth_backend == "tiny" or self.cfg.rgb_segmentation
        if not visuals:
            # Without a renderer pybullet also skips turning every new body's shapes into TinyRenderer
            # meshes, which is most of the cost of creating a body (0.4 -> 0.1 ms for a cylinder).
            renderer = pb.loadPlugin("tinyRendererPlugin", physicsClientId=self.client)  # its id, loaded already
            if renderer >= 0:
                pb.unloadPlugin(renderer, physicsClientId=self.client)
        self.copter = Quadrotor(self.client, self.vehicle, 1.0 / self.cfg.physics_hz, visuals=visuals)
        self.scene = Scene(
            self.client,
            visuals=visuals,
            probe_cylinder=(self.vehicle.guard_radius, self.vehicle.body_height),
            per_obstacle_bodies=self.cfg.rgb_segmentation,
        )
        backend = RayCastBackend(s) if self.cfg.depth_backend == "raycast" else TinyRendererBackend(self.client, s)
        self.sensor = DepthSensor(s, backend)
        self._truth_camera: TinyRendererBackend | None = None
        if self.cfg.rgb_segmentation:
            truth_cfg = dataclasses.replace(s, width=self.cfg.rgb_width, height=self.cfg.rgb_height, noise=False)
            self._truth_camera = TinyRendererBackend(self.client, truth_cfg)
        self._fixed_world: World | None = self._load_fixed_world()
        self._preparation: _PreparedWorld | None = None  # the next reset's world, see prepare_world_step
        #: Resets that used a world of :meth:`prepare_world_step` (finished or not when the reset came).
        self.prepared_resets = 0
        self.world: World | None = None
        self.route: Route | None = None
        self._sensor_rng = np.random.default_rng(0)
        self._trajectory: list[np.ndarray] = []
        self._camera_offset = np.asarray(self.vehicle.camera_offset, dtype=float)
        self._kin: Kinematics | None = None  # the copter's state after the last step / reset / place
        self._route_s = self._remaining = 0.0

    # ------------------------------------------------------------------ worlds
    def _load_fixed_world(self) -> World | None:
        cfg, radius = self.cfg, self.vehicle.guard_radius
        if cfg.scenario != "map":
            return None
        if cfg.map_text is not None:
            return world_from_text(cfg.map_text, cfg.map_cell_size, cfg.world, radius)
        path = Path(cfg.map_file)  # type: ignore[arg-type]
        if path.suffix.lower() == ".png":
            return world_from_png(path, cfg.map_cell_size, cfg.world, radius)
        if path.suffix.lower() == ".txt":
            return world_from_text(path.read_text(encoding="utf-8"), cfg.map_cell_size, cfg.world, radius, path.name)
        raise ValueError(f"map_file {path}: unknown format; allowed: .txt text map, .png floor plan")

    def _world_steps(self, rng: np.random.Generator) -> Steps[World]:
        """The episode's world from the world RNG, in short steps (see ``generation.Steps``)."""
        cfg, radius = self.cfg, self.vehicle.guard_radius
        if self._fixed_world is not None:
            return self._fixed_world
        if cfg.scenario == "corridor":
            return (yield from generate_corridor_steps(cfg.world, cfg.corridor, rng, radius))
        return (yield from generate_rooms_steps(cfg.world, cfg.rooms, rng, radius))

    def _next_world_seed(self) -> int:
        """The world seed the next ``reset()`` without a seed draws (from a copy of ``np_random``)."""
        return int(copy.deepcopy(self.np_random).integers(2**31))

    def prepare_world_step(self, seed: int | None = None) -> bool:
        """Do one short step (well under a millisecond) of generating the world that the next
        ``reset(seed=seed)`` will use (``seed=None``: the next reset without a seed); True while steps
        remain, False once that world is ready.

        For a process that would otherwise wait (a ``GroupedSubprocVecEnv`` worker waiting for actions,
        the main process waiting for the worker): ``reset()`` then only builds the prepared world,
        instead of generating it. The world is the same either way: a pure function of the world seed
        the reset draws, which is known in advance (from ``seed``, or from a copy of ``np_random``), so
        episodes do not change. A reset with another seed, or a fixed-map scenario, does not use it;
        a call for another seed starts over.
        """
        if self._fixed_world is not None or (seed is None and self._np_random is None):
            return False
        prep = self._preparation
        if prep is None or prep.request != seed:
            world_seed = self._next_world_seed() if seed is None else _world_seed_of(seed)
            prep = self._preparation = _PreparedWorld(
                seed, world_seed, self._world_steps(np.random.default_rng(world_seed))
            )
        return prep.step()

    def _set_physics(self) -> None:
        pb.setGravity(0, 0, -9.81, physicsClientId=self.client)
        pb.setTimeStep(1.0 / self.cfg.physics_hz, physicsClientId=self.client)

    def _build_world(self, world: World) -> None:
        # pybullet never frees the shapes of removed bodies; resetSimulation frees everything, so a new
        # world per episode costs no memory. The copter is re-created (its state is set by reset()).
        pb.resetSimulation(physicsClientId=self.client)
        self._set_physics()
        self.scene.forget()
        self.copter.create_body()
        self.scene.build(world)
        if isinstance(self.sensor.backend, RayCastBackend):
            self.sensor.backend.set_world(world.primitives)

    # ------------------------------------------------------------------ gym API
    def step(self, action: np.ndarray) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        if self.world is None or self.route is None:
            raise RuntimeError("call reset() before step()")
        a = np.asarray(action, dtype=np.float64)
        if a.size != 4:
            raise ValueError(f"action must have shape (4,), got {np.shape(action)}")
        values = a.ravel().tolist()
        if not all(map(math.isfinite, values)):
            raise ValueError(f"action must be finite, got {values}")
        if min(values) < -1.0 - 1e-6 or max(values) > 1.0 + 1e-6:
            gym.logger.warn(f"action {values} outside [-1, 1]; clipped")
            values = [min(1.0, max(-1.0, x)) for x in values]
        yaw = self._kin.yaw
        cy, sy = math.cos(yaw), math.sin(yaw)
        speed = self.cfg.max_speed
        vf, vl, vu = speed * values[0], speed * values[1], speed * values[2]
        v_cmd = (cy * vf - sy * vl, sy * vf + cy * vl, vu)
        yaw_rate = self.cfg.max_yaw_rate * values[3]
        collided = False
        c, body, copter, scene = self.client, self.copter.body_id, self.copter, self.scene
        for _ in range(self.n_substeps):
            pos = copter.apply_step(v_cmd, yaw_rate)
            # The contact Bullet would report after this step (detected at the pose before it).
            touching = scene.touching(body, pos)
            pb.stepSimulation(physicsClientId=c)
            if touching:
                collided = True
                break
        self._kin = kin = self.copter.kinematics()
        pos = kin.position
        xyz = x, y, z = pos.tolist()
        if not self.world.contains(xyz):
            collided = True
        px, py, pz = self._trajectory[-1].tolist()
        dx, dy, dz = x - px, y - py, z - pz  # Python floats: the same subtraction as on the arrays
        self._path_length += math.sqrt(dx * dx + dy * dy + dz * dz)
        self._trajectory.append(pos)
        self._steps += 1
        previous = self._remaining
        self._locate(xyz)
        r = self.cfg.reward
        reward = r.progress * (previous - self._remaining) + r.time
        gx, gy = self._goal_xy
        success = (not collided) and math.hypot(x - gx, y - gy) <= self.cfg.goal_radius
        if collided:
            reward += r.collision
        elif success:
            reward += r.success
        self._collided, self._success = collided, success
        obs = self._observe()
        if self.render_mode == "human":
            self.render()
        return obs, float(reward), bool(collided or success), False, self._info()

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        super().reset(seed=seed)
        self._world_seed = int(self.np_random.integers(2**31))
        prep, self._preparation = self._preparation, None
        if prep is not None and prep.seed == self._world_seed:
            world = prep.finish()  # prepared (in part or in whole) while the process waited
            self.prepared_resets += 1
        else:
            world = run_steps(self._world_steps(np.random.default_rng(self._world_seed)))
        if world is not self.world:
            self._build_world(world)
        self.world = world
        self.route = Route(world.route)
        self._goal = tuple(world.goal.tolist())
        self._goal_xy = self._goal[:2]
        self._sensor_rng = np.random.default_rng(int(self.np_random.integers(2**31)))
        self.copter.reset(tuple(world.start), world.start_yaw)
        self._kin = self.copter.kinematics()
        pos = self._kin.position
        self._trajectory = [pos]
        self._path_length = 0.0
        self._steps = 0
        self._collided = self._success = False
        self._locate(pos)
        obs = self._observe()
        if self.render_mode == "human":
            self.render()
        return obs, self._info()

    def place(self, position: tuple[float, float, float], yaw: float) -> dict[str, np.ndarray]:
        """Put the copter at rest, level, at ``position`` [m] and ``yaw`` [rad] in the current world
        (for tests, figures and scripted scenes); returns the observation from there."""
        if self.world is None or self.route is None:
            raise RuntimeError("call reset() before place()")
        self.copter.reset(tuple(float(v) for v in position), float(yaw))
        self._kin = self.copter.kinematics()
        pos = self._kin.position
        self._trajectory = [pos]
        self._locate(pos)
        return self._observe()

    def _locate(self, pos: np.ndarray | list[float]) -> None:
        """Project the copter's position on the route once per step: the remaining route length
        (reward) and the arc length the state's waypoint is looked ahead from."""
        assert self.route is not None
        s, d = self.route.project(pos[:2])
        self._route_s = s
        self._remaining = self.route.length - s + d  # == Route.remaining(pos)

    # ------------------------------------------------------------------ observation
    def camera_pose(self, kin: Kinematics | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Kinect optical centre [m] and camera-to-world rotation (x forward, y left, z up), of the
        copter's current pose or of ``kin``."""
        if kin is None:
            kin = self.copter.kinematics()
        rot = kin.rotation
        return kin.position + rot @ self._camera_offset, rot

    def _observe(self) -> dict[str, np.ndarray]:
        origin, rot = self.camera_pose(self._kin)
        self.sensor.capture(origin, rot, self._sensor_rng)
        return {"depth": self.sensor.depth_u8()[None], "state": self._state()}

    def ground_truth(self) -> GroundTruthFrame:
        """RGB frame, clamped depth [m] and segmentation labels from the pose of the last depth frame
        (see :class:`GroundTruthFrame`); needs ``rgb_segmentation=True``."""
        if self._truth_camera is None:
            raise RuntimeError("ground_truth() needs the env option rgb_segmentation=True")
        if self.world is None:
            raise RuntimeError("call reset() before ground_truth()")
        cam = self._truth_camera
        origin, rot = self.camera_pose(self._kin)
        w, h = cam.cfg.width, cam.cfg.height
        _, _, rgba, buf, seg = pb.getCameraImage(
            w,
            h,
            viewMatrix=cam.view_matrix(origin, rot),
            projectionMatrix=cam.projection,
            shadow=0,
            renderer=pb.ER_TINY_RENDERER,
            physicsClientId=self.client,
        )
        rgb = np.ascontiguousarray(np.asarray(rgba, dtype=np.uint8).reshape(h, w, 4)[..., :3])
        depth_m = clamp_depth(cam.z_depth(buf), cam.cfg)
        seg = np.asarray(seg, dtype=np.int64).reshape(h, w)
        bodies = self.scene.body_labels
        lut = np.full(max(bodies, default=0) + 2, LABEL_NONE, dtype=np.int32)  # index body + 1 (-1 = nothing)
        for body, label in bodies.items():
            lut[body + 1] = label
        inside = (seg >= -1) & (seg < len(lut) - 1)
        labels = np.where(inside, lut[np.clip(seg + 1, 0, len(lut) - 1)], LABEL_NONE).astype(np.int32)
        return GroundTruthFrame(rgb, depth_m, labels)

    def _state(self) -> np.ndarray:
        assert self.world is not None and self.route is not None
        kin = self._kin
        # Python floats: the same arithmetic as on numpy scalars, without an array per term.
        px, py, pz = kin.position.tolist()
        vx, vy, vz = kin.velocity.tolist()
        yaw = kin.yaw
        cy, sy = math.cos(yaw), math.sin(yaw)
        wx, wy = self.route.point_at_xy(self._route_s + self.cfg.route_lookahead)  # Route.waypoint(pos)
        gx, gy, gz = self._goal
        wx, wy, gx, gy, up = wx - px, wy - py, gx - px, gy - py, gz - pz
        state = np.array(
            (
                cy * wx + sy * wy,  # waypoint and goal share the goal's height
                -sy * wx + cy * wy,
                up,
                cy * gx + sy * gy,
                -sy * gx + cy * gy,
                up,
                cy * vx + sy * vy,
                -sy * vx + cy * vy,
                vz,
                float(kin.angular_velocity_body[2]),
                pz,
                sy,
                cy,
                kin.roll,
                kin.pitch,
            ),
            dtype=np.float32,
        )
        # == np.clip(state, _STATE_LOW, _STATE_LIMITS) (NaN stays NaN), as two ufuncs without its wrapper.
        return np.minimum(np.maximum(state, _STATE_LOW, out=state), _STATE_LIMITS, out=state)

    def _info(self) -> dict[str, Any]:
        assert self.world is not None and self.route is not None
        pos = self._trajectory[-1]
        return {
            "is_success": bool(self._success),
            "collision": bool(self._collided),
            "path_length": float(self._path_length),
            "shortest_path_length": float(self.world.shortest_path_length),
            "position": _info_vector(pos),
            "yaw": float(self._kin.yaw),
            "velocity": _info_vector(self._kin.velocity),
            "route_remaining": float(self._remaining),
            "progress": float(self.route.length - self._remaining),
            "world_seed": int(self._world_seed),
        }

    def trajectory(self) -> np.ndarray:
        """Positions ``(T, 3)`` [m] of the current episode, one per step."""
        return np.array(self._trajectory)

    # ------------------------------------------------------------------ render / close
    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array' to gym.make")
            return None
        if self.world is None:
            raise RuntimeError("call reset() before render()")
        if self.render_mode == "human":
            pos = self.copter.position()
            pb.resetDebugVisualizerCamera(
                2.5, math.degrees(self.copter.yaw()) - 90, -25, pos.tolist(), physicsClientId=self.client
            )
            return None
        return self._render_rgb()

    def _render_rgb(self, width: int = 480, height: int = 360) -> np.ndarray:
        pos = self.copter.position()
        yaw = self.copter.yaw()
        back = np.array([math.cos(yaw), math.sin(yaw), 0.0])
        eye = pos - 2.2 * back + np.array([0.0, 0.0, 1.0])
        eye[2] = min(eye[2], self.world.wall_height - 0.1)  # type: ignore[union-attr]
        view = pb.computeViewMatrix(eye.tolist(), (pos + 0.8 * back).tolist(), [0, 0, 1], physicsClientId=self.client)
        proj = pb.computeProjectionMatrixFOV(70.0, width / height, 0.05, 30.0, physicsClientId=self.client)
        _, _, rgba, _, _ = pb.getCameraImage(
            width,
            height,
            view,
            proj,
            shadow=0,
            renderer=pb.ER_TINY_RENDERER,
            flags=pb.ER_NO_SEGMENTATION_MASK,
            physicsClientId=self.client,
        )
        frame = np.ascontiguousarray(np.asarray(rgba, dtype=np.uint8).reshape(height, width, 4)[..., :3])
        inset = self.map_image(scale_px=max(2, int(160 / max(self.world.size))))  # type: ignore[union-attr]
        ih, iw = inset.shape[:2]
        ih, iw = min(ih, height // 2), min(iw, width // 2)
        frame[:ih, width - iw :] = cv2.resize(inset, (iw, ih), interpolation=cv2.INTER_AREA)
        depth = cv2.resize(self.sensor.depth_u8(), (width // 4, height // 4), interpolation=cv2.INTER_NEAREST)
        frame[height - depth.shape[0] :, : depth.shape[1]] = depth[..., None]
        return frame

    def map_image(self, scale_px: int = 10) -> np.ndarray:
        """Top-down RGB image (north up) of floor map, clutter, route, trajectory, start and goal."""
        assert self.world is not None
        world = self.world
        occ = np.flipud(world.occupancy.occupancy)
        walls = np.flipud(world.floor_map.occupancy)
        img = np.full(occ.shape + (3,), 255, np.uint8)
        img[occ] = (170, 120, 90)
        img[walls] = (40, 40, 40)
        img = cv2.resize(
            img,
            None,
            fx=scale_px * world.floor_map.resolution,
            fy=scale_px * world.floor_map.resolution,
            interpolation=cv2.INTER_NEAREST,
        )
        h = img.shape[0]

        def px(xy: np.ndarray) -> np.ndarray:
            return np.stack([xy[..., 0] * scale_px, h - xy[..., 1] * scale_px], axis=-1).astype(np.int32)

        cv2.polylines(img, [px(world.route)], False, (60, 160, 60), 1)
        traj = self.trajectory()
        if len(traj) > 1:
            cv2.polylines(img, [px(traj[:, :2])], False, (200, 30, 30), 2)
        cv2.circle(img, tuple(px(world.start[:2]).tolist()), 4, (30, 30, 200), -1)
        cv2.circle(img, tuple(px(world.goal[:2]).tolist()), 5, (30, 180, 30), -1)
        return img

    def close(self) -> None:
        if getattr(self, "client", None) is not None and pb.isConnected(self.client):
            pb.disconnect(self.client)
        self.client = None  # type: ignore[assignment]

    # ------------------------------------------------------------------ pickling
    def __getstate__(self) -> dict[str, Any]:
        state: dict[str, Any] = {"init_args": self._init_args, "np_random": None, "episode": None}
        if self._np_random is not None:
            state["np_random"] = self.np_random.bit_generator.state
        if self.world is not None:
            state["episode"] = {
                "world": self.world,
                "world_seed": self._world_seed,
                "copter": self.copter.snapshot(),
                "sensor_rng": self._sensor_rng.bit_generator.state,
                "trajectory": self._trajectory,
                "path_length": self._path_length,
                "steps": self._steps,
                "collided": self._collided,
                "success": self._success,
                "remaining": self._remaining,
            }
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        args = dict(state["init_args"])
        self.__init__(**args)  # type: ignore[misc]
        if state["np_random"] is not None:
            self._np_random = np.random.default_rng()
            self._np_random.bit_generator.state = state["np_random"]
        ep = state["episode"]
        if ep is not None:
            self.world = ep["world"]
            self._build_world(self.world)
            self.route = Route(self.world.route)
            self._goal = tuple(self.world.goal.tolist())
            self._goal_xy = self._goal[:2]
            self._world_seed = ep["world_seed"]
            self.copter.restore(ep["copter"])
            self._sensor_rng = np.random.default_rng()
            self._sensor_rng.bit_generator.state = ep["sensor_rng"]
            self._trajectory = list(ep["trajectory"])
            self._path_length = ep["path_length"]
            self._steps = ep["steps"]
            self._collided, self._success = ep["collided"], ep["success"]
            self._kin = self.copter.kinematics()
            self._locate(self._kin.position)
            self._remaining = ep["remaining"]
