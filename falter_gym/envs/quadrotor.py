"""Rigid-body quadrotor in pybullet: four rotor thrusts with first-order lag, rotor drag torque,
linear aerodynamic drag, and a cascaded controller (velocity PI -> attitude PD -> motor mixer).

The body is simulated by pybullet; this module computes and applies the forces every physics step
and exposes the state through named accessors (``position()``, ``velocity_body()``, ...).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pybullet as pb

from falter_gym.envs.vehicle import VehicleConfig

GRAVITY = 9.81  # [m/s^2]


@dataclass
class RigidState:
    """A snapshot of the copter's dynamic state, for reset and pickling."""

    position: tuple[float, float, float]
    orientation: tuple[float, float, float, float]
    linear_velocity: tuple[float, float, float]
    angular_velocity: tuple[float, float, float]
    motor_thrust: tuple[float, float, float, float]
    velocity_integral: tuple[float, float, float]


class CascadedController:
    """Velocity PI -> attitude PD -> per-motor thrust, X configuration.

    Set-points: world-frame velocity [m/s] and yaw rate [rad/s]. Outputs motor thrusts [N].
    """

    def __init__(self, vehicle: VehicleConfig) -> None:
        self.vehicle = vehicle
        g = vehicle.controller
        self.kp_v, self.ki_v, self.i_limit = g.velocity_p, g.velocity_i, g.velocity_i_limit
        self.tan_tilt = math.tan(math.radians(g.max_tilt_deg))
        self.kp_att, self.kd_att, self.kp_yaw = g.attitude_p, g.attitude_d, g.yaw_rate_p
        self.integral = [0.0, 0.0, 0.0]
        a = vehicle.arm_length / math.sqrt(2.0)
        # Motor positions in the body frame: front-left, rear-left, rear-right, front-right.
        self.motor_xy = ((a, a), (-a, a), (-a, -a), (a, -a))
        km = vehicle.yaw_torque_coefficient
        mix = np.array(
            [
                [1.0, 1.0, 1.0, 1.0],
                [y for _, y in self.motor_xy],
                [-x for x, _ in self.motor_xy],
                [km * s for s in vehicle.rotor_directions],
            ]
        )
        self.unmix = np.linalg.inv(mix)  # [T, tx, ty, tz] -> four thrusts
        # The same numbers as Python floats: the mixer runs 240 times a second, numpy scalars are slow.
        self._unmix_rows = tuple(tuple(float(v) for v in row) for row in self.unmix)

    def reset(self, integral: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> None:
        self.integral = list(integral)

    def thrusts(
        self,
        v_cmd: tuple[float, float, float],
        yaw_rate_cmd: float,
        rot: tuple[float, ...],
        v: tuple[float, float, float],
        w_body: tuple[float, float, float],
        dt: float,
    ) -> tuple[float, float, float, float]:
        """Motor thrust commands [N] for world velocity set-point ``v_cmd`` [m/s], yaw rate [rad/s].

        ``rot`` is the row-major body-to-world rotation matrix (9 floats), ``v`` the world velocity
        [m/s], ``w_body`` the body angular velocity [rad/s], ``dt`` the control period [s].
        """
        veh = self.vehicle
        acc = [0.0, 0.0, 0.0]
        for k in range(3):
            err = v_cmd[k] - v[k]
            self.integral[k] = min(self.i_limit, max(-self.i_limit, self.integral[k] + err * dt))
            acc[k] = self.kp_v * err + self.ki_v * self.integral[k]
        acc[2] += GRAVITY
        acc[2] = max(acc[2], 0.2 * GRAVITY)
        horiz = math.hypot(acc[0], acc[1])
        limit = self.tan_tilt * acc[2]
        if horiz > limit:
            acc[0] *= limit / horiz
            acc[1] *= limit / horiz
        # Current yaw from the body x axis projected on the floor.
        yaw = math.atan2(rot[3], rot[0])
        cy, sy = math.cos(yaw), math.sin(yaw)
        ax_h = cy * acc[0] + sy * acc[1]
        ay_h = -sy * acc[0] + cy * acc[1]
        pitch_d = math.atan2(ax_h, acc[2])
        roll_d = math.atan2(-ay_h, math.hypot(ax_h, acc[2]))
        # Current roll/pitch (ZYX convention) from the rotation matrix.
        pitch = math.asin(max(-1.0, min(1.0, -rot[6])))
        roll = math.atan2(rot[7], rot[8])
        # Thrust along the current body z axis.
        thrust = veh.mass * (acc[0] * rot[2] + acc[1] * rot[5] + acc[2] * rot[8])
        ix, iy, iz = veh.inertia
        tx = ix * (self.kp_att * (roll_d - roll) - self.kd_att * w_body[0])
        ty = iy * (self.kp_att * (pitch_d - pitch) - self.kd_att * w_body[1])
        tz = iz * self.kp_yaw * (yaw_rate_cmd - w_body[2])
        fmax = veh.max_thrust
        out = []
        for u0, u1, u2, u3 in self._unmix_rows:
            f = u0 * thrust + u1 * tx + u2 * ty + u3 * tz
            out.append(min(fmax, max(0.0, f)))
        return out[0], out[1], out[2], out[3]


class Quadrotor:
    """The copter's pybullet body plus its motors and controller.

    Args:
        client: pybullet physics client id.
        vehicle: physical constants.
        physics_dt: physics step [s].
    """

    def __init__(self, client: int, vehicle: VehicleConfig, physics_dt: float, visuals: bool = True) -> None:
        self.client = client
        self.vehicle = vehicle
        self.dt = physics_dt
        self.visuals = visuals
        self.controller = CascadedController(vehicle)
        self.motor_alpha = 1.0 - math.exp(-physics_dt / max(vehicle.motor_time_constant, 1e-9))
        self.hover_thrust = vehicle.mass * GRAVITY / 4.0
        self.motor_thrust = [self.hover_thrust] * 4
        # Rotor drag torque about body z per newton of thrust, per motor (spin sense * k_m).
        self._yaw_per_newton = tuple(float(d) * vehicle.yaw_torque_coefficient for d in vehicle.rotor_directions)
        self.body_id = self.create_body()

    def create_body(self) -> int:
        """(Re-)create the copter's pybullet body, e.g. after ``pb.resetSimulation``; returns its id."""
        self.body_id = self._create_body()
        return self.body_id

    def _create_body(self) -> int:
        veh, c = self.vehicle, self.client
        col = pb.createCollisionShape(
            pb.GEOM_CYLINDER, radius=veh.guard_radius, height=veh.body_height, physicsClientId=c
        )
        if not self.visuals:
            return self._finish_body(col, -1)
        a = veh.arm_length / math.sqrt(2.0)
        r_prop = veh.propeller_diameter / 2.0
        shapes = [pb.GEOM_BOX] + [pb.GEOM_CYLINDER] * 4
        vis = pb.createVisualShapeArray(
            shapeTypes=shapes,
            halfExtents=[[0.1, 0.1, 0.04]] + [[0, 0, 0]] * 4,
            radii=[0.0] + [r_prop] * 4,
            lengths=[0.0] + [0.01] * 4,
            rgbaColors=[[0.15, 0.15, 0.18, 1.0]] + [[0.85, 0.2, 0.1, 1.0]] * 4,
            visualFramePositions=[[0, 0, 0]] + [[x, y, 0.05] for x, y in ((a, a), (-a, a), (-a, -a), (a, -a))],
            physicsClientId=c,
        )
        return self._finish_body(col, vis)

    def _finish_body(self, col: int, vis: int) -> int:
        veh, c = self.vehicle, self.client
        body = pb.createMultiBody(
            baseMass=veh.mass,
            baseCollisionShapeIndex=col,
            baseVisualShapeIndex=vis,
            basePosition=[0, 0, 1],
            physicsClientId=c,
        )
        pb.changeDynamics(
            body,
            -1,
            localInertiaDiagonal=list(veh.inertia),
            linearDamping=0.0,
            angularDamping=0.0,
            physicsClientId=c,
        )
        return body

    # ------------------------------------------------------------------ state
    def reset(self, position: tuple[float, float, float], yaw: float) -> None:
        """Place the copter at rest, level, hovering (motors at hover thrust)."""
        orn = pb.getQuaternionFromEuler([0.0, 0.0, yaw])
        self.restore(RigidState(tuple(position), orn, (0, 0, 0), (0, 0, 0), (self.hover_thrust,) * 4, (0, 0, 0)))

    def snapshot(self) -> RigidState:
        pos, orn = pb.getBasePositionAndOrientation(self.body_id, physicsClientId=self.client)
        lin, ang = pb.getBaseVelocity(self.body_id, physicsClientId=self.client)
        return RigidState(pos, orn, lin, ang, tuple(self.motor_thrust), tuple(self.controller.integral))

    def restore(self, state: RigidState) -> None:
        c = self.client
        pb.resetBasePositionAndOrientation(self.body_id, state.position, state.orientation, physicsClientId=c)
        pb.resetBaseVelocity(self.body_id, state.linear_velocity, state.angular_velocity, physicsClientId=c)
        self.motor_thrust = list(state.motor_thrust)
        self.controller.reset(state.velocity_integral)

    def pose(self) -> tuple[tuple[float, float, float], tuple[float, float, float, float]]:
        """World position [m] and orientation quaternion (x, y, z, w)."""
        return pb.getBasePositionAndOrientation(self.body_id, physicsClientId=self.client)

    def position(self) -> np.ndarray:
        return np.array(self.pose()[0])

    def rotation(self) -> np.ndarray:
        """Body-to-world rotation matrix (3, 3)."""
        return np.array(pb.getMatrixFromQuaternion(self.pose()[1])).reshape(3, 3)

    def yaw(self) -> float:
        r = pb.getMatrixFromQuaternion(self.pose()[1])
        return math.atan2(r[3], r[0])

    def roll_pitch(self) -> tuple[float, float]:
        """Roll and pitch [rad] (ZYX Euler angles: R = Rz(yaw) Ry(pitch) Rx(roll))."""
        r = pb.getMatrixFromQuaternion(self.pose()[1])
        return math.atan2(r[7], r[8]), math.asin(max(-1.0, min(1.0, -r[6])))

    def velocity_world(self) -> np.ndarray:
        return np.array(pb.getBaseVelocity(self.body_id, physicsClientId=self.client)[0])

    def angular_velocity_body(self) -> np.ndarray:
        w = np.array(pb.getBaseVelocity(self.body_id, physicsClientId=self.client)[1])
        return self.rotation().T @ w

    # ---------------------------------------------------------------- physics
    def apply_step(self, v_cmd_world: tuple[float, float, float], yaw_rate_cmd: float) -> tuple[float, float, float]:
        """Compute and apply one physics step's rotor forces, drag torque and aerodynamic drag;
        returns the body position [m] the forces were computed at.

        Each rotor's thrust follows its command with first-order lag and acts along the body z axis at
        its motor; its drag torque acts about body z. pybullet sums every external force applied to a
        body into one force at the centre of mass plus the torque ``(p - com) x F``, so the four thrusts
        and the linear drag are applied as that resultant: the total force at the centre of mass and
        the total torque ``R (sum y_i f_i, -sum x_i f_i, k_m sum s_i f_i)`` (motor ``i`` at body
        ``(x_i, y_i, 0)``, thrust ``f_i``, spin sense ``s_i``) -- physically the same forces in two
        pybullet calls instead of six.

        Call once before every ``stepSimulation`` (pybullet clears external forces after a step).
        """
        c, body = self.client, self.body_id
        pos, orn = pb.getBasePositionAndOrientation(body, physicsClientId=c)
        lin, ang = pb.getBaseVelocity(body, physicsClientId=c)
        r = pb.getMatrixFromQuaternion(orn)
        w_body = (
            r[0] * ang[0] + r[3] * ang[1] + r[6] * ang[2],
            r[1] * ang[0] + r[4] * ang[1] + r[7] * ang[2],
            r[2] * ang[0] + r[5] * ang[1] + r[8] * ang[2],
        )
        cmd = self.controller.thrusts(v_cmd_world, yaw_rate_cmd, r, lin, w_body, self.dt)
        alpha = self.motor_alpha
        thrust = self.motor_thrust
        total = roll_moment = pitch_moment = yaw_moment = 0.0
        for i, (mx, my) in enumerate(self.controller.motor_xy):
            f = thrust[i] + alpha * (cmd[i] - thrust[i])
            thrust[i] = f
            total += f
            roll_moment += my * f  # (x, y, 0) x (0, 0, f) = (y f, -x f, 0)
            pitch_moment -= mx * f
            yaw_moment += self._yaw_per_newton[i] * f
        cd = self.vehicle.drag_coefficient
        force = (r[2] * total - cd * lin[0], r[5] * total - cd * lin[1], r[8] * total - cd * lin[2])
        torque = (
            r[0] * roll_moment + r[1] * pitch_moment + r[2] * yaw_moment,
            r[3] * roll_moment + r[4] * pitch_moment + r[5] * yaw_moment,
            r[6] * roll_moment + r[7] * pitch_moment + r[8] * yaw_moment,
        )
        pb.applyExternalForce(body, -1, force, pos, pb.WORLD_FRAME, physicsClientId=c)
        pb.applyExternalTorque(body, -1, torque, pb.WORLD_FRAME, physicsClientId=c)
        return pos
