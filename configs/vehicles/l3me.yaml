# FALTER quadrocopter: MikroKopter basic set L3-ME (HiSystems GmbH) carrying a Kinect (thesis ch. 4.1).
# The thesis gives the kit (frame, four brushless motors of 440 W nominal in total, 8/10/12 inch
# propellers, FlightCtrl 2.0 ME, RB-100 RoBoard, 8 SRF08 sonars, 2 IR rangers) but no masses or
# dimensions; the values below are assumptions, each with its reasoning.
name: MikroKopter L3-ME + Kinect (FALTER)
# Take-off mass [kg]: L3-ME frame with motors, ESCs and FlightCtrl ~0.9 kg, 4S 3300 mAh LiPo ~0.35 kg,
# RoBoard RB-100 + sonars ~0.15 kg, Kinect with stand and housing removed ~0.4 kg.
mass: 1.8
# Principal moments of inertia [kg m^2]: point masses of ~0.15 kg per motor+arm at the arm length plus
# a 1.2 kg central body (battery, Kinect) of ~0.25 m size: Ixx = Iyy ~ 4*0.15*0.23^2/2 + 0.008.
inertia: [0.024, 0.024, 0.040]
# Motor axis to centre [m]: L3-ME motor-to-motor diagonal ~0.46 m (the thesis's copter rectangle of
# 150x50 px at 3 m, ch. 6.1, is 0.77 m x 0.25 m, which matches this span with 10 inch props and a guard).
arm_length: 0.23
# Propeller diameter [m]: the 10 inch propellers of the kit.
propeller_diameter: 0.254
# Collision shape [m]: a cylinder enclosing frame, propellers and the propeller guard (radius) and the
# hub, Kinect and landing gear (height). 2*0.38 = 0.76 m wide, 0.25 m tall: the thesis's rectangle.
guard_radius: 0.38
body_height: 0.25
# Maximum thrust per motor [N]: 440 W over four motors (110 W each) with 10 inch props gives about
# 0.8-0.9 kgf per rotor on MK3538-class motors; 8.0 N -> thrust-to-weight 1.8.
max_thrust: 8.0
# First-order motor + ESC lag (time constant) [s], typical of 10 inch props on brushless motors.
motor_time_constant: 0.03
# Rotor drag torque per unit thrust [m] (k_m / k_f), typical for 10 inch props.
yaw_torque_coefficient: 0.016
# Linear aerodynamic drag [N s/m] of the frame (applied at the centre of mass against the velocity).
drag_coefficient: 0.35
# Kinect optical centre in the body frame [m]: at the front of the hub, under the propeller plane
# (x forward, y left, z up). The camera looks along body +x, level.
camera_offset: [0.25, 0.0, -0.08]
# Rotor spin sense per motor in X configuration, order: front-left, rear-left, rear-right, front-right.
# +1: the rotor's drag torque on the body is about +z.
rotor_directions: [1, -1, 1, -1]
controller:
  # Velocity loop (PI) [1/s], [1/s^2]; output an acceleration set-point.
  velocity_p: 3.5
  velocity_i: 1.2
  velocity_i_limit: 1.0       # [m/s s] integrator clamp per axis
  max_tilt_deg: 25.0          # [deg] attitude set-point limit
  # Attitude loop (PD) [1/s^2], [1/s]; output angular accelerations.
  attitude_p: 110.0
  attitude_d: 17.0
  # Yaw-rate loop (P) [1/s].
  yaw_rate_p: 6.0
