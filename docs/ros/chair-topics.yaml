# A typical chair: two front scanners (their drivers publish /front_left/scan and /front_right/scan in their
# own frames, with base_link -> front_left / front_right on /tf_static from the robot_state_publisher) and a
# joystick whose node publishes sensor_msgs/Joy on /joy (axis 1 forward, axis 0 left, button 0 = help).
course: lab-corridor            # the course name the recorded bags are filed under (lad dataset build)
stamps: header
scans:
- topic: /front_left/scan
- topic: /front_right/scan
mounts:                         # only if the chair publishes no /tf_static: base_link -> scanner [x, y, yaw]
  front_left: [0.82, 0.36, 0.7854]
  front_right: [0.82, -0.36, -0.7854]
driver: {topic: /joy, linear_axis: 1, angular_axis: 0, scale: [1.0, 1.0]}
assistant: {topic: /joy_assist, angular_axis: 0}
help: {topic: /joy, button: 0}
gaze: null
intended: null
