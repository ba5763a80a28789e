# ARTA — Assistive Robot for Transport of Adults (thesis §3.2.1): an adult powered wheelchair with
# rear drive wheels, two short-range scanners on its front corners and a long-range one at the back.
# Values are SI (metres, seconds, radians) unless the key ends in _deg (degrees).
name: arta
description: Adult powered wheelchair (1.10 x 0.68 m), two 4 m front-corner scanners and a 30 m rear scanner
footprint:  # [m] outline in base_link (x forward, y left), origin midway between the drive wheels
  - [-0.30, -0.34]
  - [0.80, -0.34]
  - [0.80, 0.34]
  - [-0.30, 0.34]
wheel_separation: 0.56  # [m] between the drive wheels' contact points
wheel_radius: 0.17  # [m]
max_linear_speed: 1.0  # [m/s] forward
max_reverse_speed: 0.5  # [m/s] backwards
max_angular_speed: 1.0  # [rad/s]
max_linear_acceleration: 0.8  # [m/s²], also deceleration
max_angular_acceleration: 1.5  # [rad/s²], also deceleration
# How the limits combine: null keeps the linear and angular speed limits independent (lad's model so far,
# and the thesis'); a number [m/s] makes the wheels share it, |v| + |w| * wheel_separation / 2 <= it.
max_wheel_speed: null
joystick_deadzone: 0.05  # fraction of each joystick axis that reads as zero
joystick_exponent: 1.0  # response curve beyond the deadzone, 1 = linear
scanners:
  # On the front corners, 2 cm proud of the outline and facing diagonally outwards, so each 240° view
  # sweeps its side and the front. The rear scanner sits just behind the back edge: the chair's own body
  # blocks the forward part of its 270° view (those beams read nan).
  - name: front_left
    x: 0.82  # [m]
    y: 0.36  # [m]
    yaw_deg: 45.0  # [deg]
    fov_deg: 240.0  # [deg]
    resolution_deg: 0.5  # [deg]
    range_min: 0.05  # [m]
    range_max: 4.0  # [m]
    noise_std: 0.01  # [m]
  - name: front_right
    x: 0.82
    y: -0.36
    yaw_deg: -45.0
    fov_deg: 240.0
    resolution_deg: 0.5
    range_min: 0.05
    range_max: 4.0
    noise_std: 0.01
  - name: rear
    x: -0.32
    y: 0.0
    yaw_deg: 180.0
    fov_deg: 270.0
    resolution_deg: 0.5
    range_min: 0.05
    range_max: 30.0
    noise_std: 0.02
