"""The environment's configuration: presets in ``configs/env/*.yaml``, overridable by keyword."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from falter_gym.config import ConfigError, build, load_preset, merge, nested, param
from falter_gym.envs.generation import CorridorConfig, RoomsConfig, WorldConfig
from falter_gym.envs.sensor import SensorConfig

SCENARIOS = ("rooms", "corridor", "map")
DEPTH_BACKENDS = ("raycast", "tiny")


@dataclass(frozen=True)
class RewardConfig:
    """Dense reward terms (see the env docstring)."""

    progress: float = param(1.0, "reward per metre of progress along the route [1/m]")
    collision: float = param(-10.0, "added on the step that collides", high=0.0)
    success: float = param(10.0, "added on the step that reaches the goal", low=0.0)
    time: float = param(-0.01, "added every step", high=0.0)


@dataclass(frozen=True)
class EnvConfig:
    """Every parameter of ``falter_gym`` environments."""

    scenario: str = param("rooms", "world source", choices=SCENARIOS)
    map_file: str | None = param(None, "scenario 'map': a .txt text map or a .png floor plan")
    map_text: str | None = param(None, "scenario 'map': the text map itself (instead of map_file)")
    map_cell_size: float = param(0.5, "scenario 'map': metres per text character / PNG pixel [m]", low=0.01)
    world: WorldConfig = nested(WorldConfig, "shared world parameters (heights, resolution, clutter)")
    rooms: RoomsConfig = nested(RoomsConfig, "scenario 'rooms' layout")
    corridor: CorridorConfig = nested(CorridorConfig, "scenario 'corridor' layout")
    sensor: SensorConfig = nested(SensorConfig, "Kinect depth camera")
    depth_backend: str = param(
        "raycast", "depth renderer: exact analytic ray casting or pybullet TinyRenderer", choices=DEPTH_BACKENDS
    )
    vehicle: str = param("l3me", "vehicle preset name (configs/vehicles) or YAML path")
    reward: RewardConfig = nested(RewardConfig, "reward terms")
    max_speed: float = param(1.5, "action scale for velocity set-points [m/s] (ch. 8)", low=0.05, high=10.0)
    max_yaw_rate: float = param(1.0, "action scale for the yaw-rate set-point [rad/s]", low=0.05, high=10.0)
    goal_radius: float = param(0.5, "success when the horizontal distance to the goal is below this [m]", low=0.05)
    route_lookahead: float = param(1.0, "distance of the route waypoint ahead along the route [m]", low=0.1)
    rgb_segmentation: bool = param(
        False,
        "ground truth for perception: build one pybullet body per obstacle with visual shapes so that "
        "FalterEnv.ground_truth() can render an RGB frame and a segmentation mask from the Kinect's pose "
        "(costs time; off for training)",
    )
    rgb_width: int = param(320, "ground_truth() image width [px] (Kinect RGB is 640)", low=8, high=1280)
    rgb_height: int = param(240, "ground_truth() image height [px] (Kinect RGB is 480)", low=6, high=960)
    physics_hz: int = param(240, "physics rate [Hz]", low=60, high=2000)
    agent_hz: int = param(15, "agent rate = depth frame rate [Hz] (ch. 4.2)", low=1, high=240)

    def __post_init__(self) -> None:
        if self.physics_hz % self.agent_hz:
            raise ValueError(f"physics_hz {self.physics_hz} must be a multiple of agent_hz {self.agent_hz}")
        if self.scenario == "map" and (self.map_file is None) == (self.map_text is None):
            raise ValueError("scenario 'map' needs exactly one of map_file or map_text")


def load_env_config(config: str | None = "default", **overrides: Any) -> EnvConfig:
    """Preset (name in ``configs/env`` or YAML path) merged with keyword overrides, validated."""
    data: dict[str, Any] = {}
    if config is not None:
        data = load_preset(config, "env")
    try:
        return build(EnvConfig, merge(data, overrides))
    except ConfigError:
        raise
