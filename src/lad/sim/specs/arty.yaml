# ARTY — Assistive Robot for Transport of Youngsters (thesis §3.2.1): a children's powered wheelchair,
# smaller and slower than ARTA, with three short-range scanners on its front, back-left and back-right.
# Values are SI (metres, seconds, radians) unless the key ends in _deg (degrees).
name: arty
description: Children's powered wheelchair (0.85 x 0.55 m), three 4 m scanners at the front and back corners
footprint:  # [m] outline in base_link (x forward, y left), origin midway between the drive wheels
  - [-0.25, -0.275]
  - [0.60, -0.275]
  - [0.60, 0.275]
  - [-0.25, 0.275]
wheel_separation: 0.46  # [m] between the drive wheels' contact points
wheel_radius: 0.14  # [m]
max_linear_speed: 0.6  # [m/s] forward
max_reverse_speed: 0.3  # [m/s] backwards
max_angular_speed: 0.8  # [rad/s]
max_linear_acceleration: 0.6  # [m/s²], also deceleration
max_angular_acceleration: 1.2  # [rad/s²], also deceleration
# How the limits combine: null keeps the linear and angular speed limits independent (lad's model so far,
# and the thesis'); a number [m/s] makes the wheels share it, |v| + |w| * wheel_separation / 2 <= it.
max_wheel_speed: null
joystick_deadzone: 0.05  # fraction of each joystick axis that reads as zero
joystick_exponent: 1.0  # response curve beyond the deadzone, 1 = linear
scanners:
  # 2 cm proud of the outline at the front and the back corners: the chair's own body blocks the part of
  # each 240° view that looks back across it (those beams read nan).
  - name: front
    x: 0.62  # [m]
    y: 0.0  # [m]
    yaw_deg: 0.0  # [deg]
    fov_deg: 240.0  # [deg]
    resolution_deg: 0.5  # [deg]
    range_min: 0.05  # [m]
    range_max: 4.0  # [m]
    noise_std: 0.01  # [m]
  - name: back_left
    x: -0.27
    y: 0.295
    yaw_deg: 135.0
    fov_deg: 240.0
    resolution_deg: 0.5
    range_min: 0.05
    range_max: 4.0
    noise_std: 0.01
  - name: back_right
    x: -0.27
    y: -0.295
    yaw_deg: -135.0
    fov_deg: 240.0
    resolution_deg: 0.5
    range_min: 0.05
    range_max: 4.0
    noise_std: 0.01
