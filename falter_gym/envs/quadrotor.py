"""Rigid-body quadrotor in pybullet: four rotor thrusts with first-order lag, rotor drag torque,
linear aerodynamic drag, and a cascaded controller (velocity PI -> attitude PD -> motor mixer).

The body is simulated by pybullet; this module computes and applies the forces every physics step
and exposes the state through named accessors (``position()``, ``velocity_body()``, ...).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import pybullet as pb

from falter_gym.envs.vehicle import VehicleConfig

try:  # numba compiles the per-physics-step arithmetic; without it the same functions run as Python
    from numba import njit as _njit

    HAVE_NUMBA = True
except ImportError:  # pragma: no cover - exercised only where numba is missing
    HAVE_NUMBA = False

GRAVITY = 9.81  # [m/s^2]

# Controller parameters, packed in one float64 array for the compiled kernels (indices into it).
_KP_V, _KI_V, _I_LIMIT, _TAN_TILT, _KP_ATT, _KD_ATT, _KP_YAW, _MASS, _IX, _IY, _IZ, _FMAX = range(12)
_UNMIX = 12  # 16 entries, row-major 4x4: [T, tx, ty, tz] -> four motor thrusts
_N_PARAMS = _UNMIX + 16


def _jit(fn):  # type: ignore[no-untyped-def]
    return _njit(cache=True, nogil=True)(fn) if HAVE_NUMBA else fn


@_jit
def _cascade(p, integral, v_cmd, yaw_rate_cmd, r, v, w_body, dt, out):  # type: ignore[no-untyped-def]
    """The cascaded controller (:meth:`CascadedController.thrusts`): writes the four motor thrust
    commands [N] to ``out`` and updates the velocity ``integral`` in place. ``p``: packed parameters;
    ``r``: row-major body-to-world rotation (9); ``v``: world velocity; ``w_body``: body rates."""
    # Velocity PI -> acceleration set-point, integrator clamped per axis.
    lim = p[_I_LIMIT]
    acc = np.empty(3)
    for k in range(3):
        err = v_cmd[k] - v[k]
        integral[k] = min(lim, max(-lim, integral[k] + err * dt))
        acc[k] = p[_KP_V] * err + p[_KI_V] * integral[k]
    acc[2] += GRAVITY
    acc[2] = max(acc[2], 0.2 * GRAVITY)
    # Tilt limit: the horizontal acceleration may not exceed tan(max_tilt) times the vertical one.
    horiz = math.hypot(acc[0], acc[1])
    limit = p[_TAN_TILT] * acc[2]
    if horiz > limit:
        acc[0] *= limit / horiz
        acc[1] *= limit / horiz
    # Attitude set-point in the yaw frame; current yaw from the body x axis projected on the floor.
    yaw = math.atan2(r[3], r[0])
    cy, sy = math.cos(yaw), math.sin(yaw)
    ax_h = cy * acc[0] + sy * acc[1]
    ay_h = -sy * acc[0] + cy * acc[1]
    pitch_d = math.atan2(ax_h, acc[2])
    roll_d = math.atan2(-ay_h, math.hypot(ax_h, acc[2]))
    # Current roll/pitch (ZYX convention) from the rotation matrix.
    pitch = math.asin(max(-1.0, min(1.0, -r[6])))
    roll = math.atan2(r[7], r[8])
    # Collective thrust along the current body z axis; attitude PD and yaw-rate P -> body torques.
    thrust = p[_MASS] * (acc[0] * r[2] + acc[1] * r[5] + acc[2] * r[8])
    tx = p[_IX] * (p[_KP_ATT] * (roll_d - roll) - p[_KD_ATT] * w_body[0])
    ty = p[_IY] * (p[_KP_ATT] * (pitch_d - pitch) - p[_KD_ATT] * w_body[1])
    tz = p[_IZ] * p[_KP_YAW] * (yaw_rate_cmd - w_body[2])
    # Mixer: four motor thrusts, each within [0, max_thrust].
    for i in range(4):
        u = _UNMIX + 4 * i
        f = p[u] * thrust + p[u + 1] * tx + p[u + 2] * ty + p[u + 3] * tz
        out[i] = min(p[_FMAX], max(0.0, f))


@_jit
def _substep_wrench(p, integral, thrust, cmd, motors, alpha, drag, orn, lin, ang, v_cmd, yaw_rate_cmd, dt):  # type: ignore[no-untyped-def]
    """One physics step of :meth:`Quadrotor.apply_step`: rotation from the quaternion ``orn``
    (as Bullet's ``btMatrix3x3(q)``), controller, first-order motor lag (``thrust`` updated in place),
    and the resultant world force and torque ``(fx, fy, fz, tx, ty, tz)`` of the four rotor thrusts,
    their drag torques and the linear aerodynamic drag. ``motors``: ``(4, 3)`` rows
    ``(x, y, yaw torque per newton)`` of each motor in the body frame."""
    x, y, z, w = orn
    s = 2.0 / (x * x + y * y + z * z + w * w)
    xs, ys, zs = x * s, y * s, z * s
    wx, wy, wz = w * xs, w * ys, w * zs
    xx, xy, xz = x * xs, x * ys, x * zs
    yy, yz, zz = y * ys, y * zs, z * zs
    r = (
        1.0 - (yy + zz), xy - wz, xz + wy,
        xy + wz, 1.0 - (xx + zz), yz - wx,
        xz - wy, yz + wx, 1.0 - (xx + yy),
    )  # fmt: skip
    w_body = (
        r[0] * ang[0] + r[3] * ang[1] + r[6] * ang[2],
        r[1] * ang[0] + r[4] * ang[1] + r[7] * ang[2],
        r[2] * ang[0] + r[5] * ang[1] + r[8] * ang[2],
    )
    _cascade(p, integral, v_cmd, yaw_rate_cmd, r, lin, w_body, dt, cmd)
    total = 0.0
    roll_moment = 0.0
    pitch_moment = 0.0
    yaw_moment = 0.0
    for i in range(4):
        f = thrust[i] + alpha * (cmd[i] - thrust[i])
        thrust[i] = f
        total += f
        roll_moment += motors[i, 1] * f  # (x, y, 0) x (0, 0, f) = (y f, -x f, 0)
        pitch_moment -= motors[i, 0] * f
        yaw_moment += motors[i, 2] * f
    return (
        r[2] * total - drag * lin[0],
        r[5] * total - drag * lin[1],
        r[8] * total - drag * lin[2],
        r[0] * roll_moment + r[1] * pitch_moment + r[2] * yaw_moment,
        r[3] * roll_moment + r[4] * pitch_moment + r[5] * yaw_moment,
        r[6] * roll_moment + r[7] * pitch_moment + r[8] * yaw_moment,
    )


class Kinematics(NamedTuple):
    """The copter's state at one instant, read from pybullet once (see :meth:`Quadrotor.kinematics`)."""

    position: np.ndarray  # (3,) world [m]
    rotation: np.ndarray  # (3, 3) body-to-world
    yaw: float  # [rad]
    roll: float  # [rad], ZYX Euler angles
    pitch: float  # [rad]
    velocity: np.ndarray  # (3,) world [m/s]
    angular_velocity_body: np.ndarray  # (3,) [rad/s]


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
        p = np.zeros(_N_PARAMS)
        p[_KP_V], p[_KI_V], p[_I_LIMIT], p[_TAN_TILT] = self.kp_v, self.ki_v, self.i_limit, self.tan_tilt
        p[_KP_ATT], p[_KD_ATT], p[_KP_YAW] = self.kp_att, self.kd_att, self.kp_yaw
        p[_MASS], (p[_IX], p[_IY], p[_IZ]), p[_FMAX] = vehicle.mass, vehicle.inertia, vehicle.max_thrust
        p[_UNMIX:] = self.unmix.reshape(-1)
        self.params = p
        self.integral = np.zeros(3)
        self._cmd = np.zeros(4)

    def reset(self, integral: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> None:
        self.integral = np.array(integral, dtype=float)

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
        [m/s], ``w_body`` the body angular velocity [rad/s], ``dt`` the control period [s]. Updates the
        velocity integral. The arithmetic is :func:`_cascade` (compiled with numba when available).
        """
        _cascade(self.params, self.integral, v_cmd, yaw_rate_cmd, rot, v, w_body, dt, self._cmd)
        return float(self._cmd[0]), float(self._cmd[1]), float(self._cmd[2]), float(self._cmd[3])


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
        self.motor_thrust = np.full(4, self.hover_thrust)
        # Per motor: body-frame position (x, y) and rotor drag torque about body z per newton of thrust.
        self._motors = np.array(
            [
                (x, y, d * vehicle.yaw_torque_coefficient)
                for (x, y), d in zip(self.controller.motor_xy, vehicle.rotor_directions)
            ],
            dtype=float,
        )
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
        return RigidState(
            pos, orn, lin, ang, tuple(self.motor_thrust.tolist()), tuple(self.controller.integral.tolist())
        )

    def restore(self, state: RigidState) -> None:
        c = self.client
        pb.resetBasePositionAndOrientation(self.body_id, state.position, state.orientation, physicsClientId=c)
        pb.resetBaseVelocity(self.body_id, state.linear_velocity, state.angular_velocity, physicsClientId=c)
        self.motor_thrust = np.array(state.motor_thrust, dtype=float)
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

    def kinematics(self) -> Kinematics:
        """Position, attitude and velocities from one pybullet query each; the same values as
        :meth:`position`, :meth:`rotation`, :meth:`yaw`, :meth:`roll_pitch`, :meth:`velocity_world` and
        :meth:`angular_velocity_body`."""
        pos, orn = pb.getBasePositionAndOrientation(self.body_id, physicsClientId=self.client)
        lin, ang = pb.getBaseVelocity(self.body_id, physicsClientId=self.client)
        r = pb.getMatrixFromQuaternion(orn)
        rot = np.array(r).reshape(3, 3)
        return Kinematics(
            position=np.array(pos),
            rotation=rot,
            yaw=math.atan2(r[3], r[0]),
            roll=math.atan2(r[7], r[8]),
            pitch=math.asin(max(-1.0, min(1.0, -r[6]))),
            velocity=np.array(lin),
            angular_velocity_body=rot.T @ np.array(ang),
        )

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
        c, body, ctrl = self.client, self.body_id, self.controller
        pos, orn = pb.getBasePositionAndOrientation(body, physicsClientId=c)
        lin, ang = pb.getBaseVelocity(body, physicsClientId=c)
        fx, fy, fz, tx, ty, tz = _substep_wrench(
            ctrl.params,
            ctrl.integral,
            self.motor_thrust,
            ctrl._cmd,
            self._motors,
            self.motor_alpha,
            self.vehicle.drag_coefficient,
            orn,
            lin,
            ang,
            v_cmd_world,
            yaw_rate_cmd,
            self.dt,
        )
        pb.applyExternalForce(body, -1, (fx, fy, fz), pos, pb.WORLD_FRAME, physicsClientId=c)
        pb.applyExternalTorque(body, -1, (tx, ty, tz), pb.WORLD_FRAME, physicsClientId=c)
        return pos
