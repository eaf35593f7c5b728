"""Quadrotor parameters (``configs/vehicles/*.yaml``) as a frozen, validated dataclass."""

from __future__ import annotations

from dataclasses import dataclass

from falter_gym.config import build, load_preset, nested, param


@dataclass(frozen=True)
class ControllerGains:
    """Cascaded controller gains: velocity PI -> attitude PD -> per-motor thrust."""

    velocity_p: float = param(3.5, "velocity loop proportional gain [1/s]", low=0.0)
    velocity_i: float = param(1.2, "velocity loop integral gain [1/s^2]", low=0.0)
    velocity_i_limit: float = param(1.0, "velocity integrator clamp per axis [m]", low=0.0)
    max_tilt_deg: float = param(25.0, "largest roll/pitch set-point [deg]", low=1.0, high=60.0)
    attitude_p: float = param(110.0, "attitude proportional gain [1/s^2]", low=0.0)
    attitude_d: float = param(17.0, "attitude derivative gain [1/s]", low=0.0)
    yaw_rate_p: float = param(6.0, "yaw-rate proportional gain [1/s]", low=0.0)


@dataclass(frozen=True)
class VehicleConfig:
    """Physical constants of the quadrotor; see ``configs/vehicles/l3me.yaml`` for their sources."""

    name: str = param("quadrotor", "human-readable vehicle name")
    mass: float = param(1.8, "take-off mass [kg]", low=0.01)
    inertia: tuple[float, float, float] = param((0.024, 0.024, 0.040), "principal inertia [kg m^2]", low=1e-6)
    arm_length: float = param(0.23, "motor axis to centre [m]", low=0.01)
    propeller_diameter: float = param(0.254, "propeller diameter [m]", low=0.01)
    guard_radius: float = param(0.38, "collision cylinder radius incl. propeller guard [m]", low=0.01)
    body_height: float = param(0.25, "collision cylinder height [m]", low=0.01)
    max_thrust: float = param(8.0, "maximum thrust per motor [N]", low=0.0)
    motor_time_constant: float = param(0.03, "first-order motor lag [s]", low=0.0)
    yaw_torque_coefficient: float = param(0.016, "rotor drag torque per thrust [m]", low=0.0)
    drag_coefficient: float = param(0.35, "linear aerodynamic drag [N s/m]", low=0.0)
    camera_offset: tuple[float, float, float] = param((0.25, 0.0, -0.08), "Kinect position, body frame [m]")
    rotor_directions: tuple[int, int, int, int] = param((1, -1, 1, -1), "rotor torque sense FL, RL, RR, FR")
    controller: ControllerGains = nested(ControllerGains, "cascaded controller gains")

    def __post_init__(self) -> None:
        if sorted(self.rotor_directions) != [-1, -1, 1, 1]:
            raise ValueError(f"rotor_directions must hold two +1 and two -1, got {self.rotor_directions}")
        if 4 * self.max_thrust <= self.mass * 9.81:
            raise ValueError(f"max_thrust {self.max_thrust} N x 4 cannot lift mass {self.mass} kg")
        if self.guard_radius < self.arm_length + self.propeller_diameter / 2:
            raise ValueError("guard_radius must enclose the propellers (arm_length + propeller_diameter/2)")


def load_vehicle(name_or_path: str) -> VehicleConfig:
    """Load a vehicle preset by name (``configs/vehicles/<name>.yaml``) or from a YAML path."""
    return build(VehicleConfig, load_preset(name_or_path, "vehicles"), prefix="vehicle.")
