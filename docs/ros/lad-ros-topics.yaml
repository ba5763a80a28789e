# The topic map of a `rosbag record` of `lad ros sim` + `lad ros driver` + `lad ros assist` (ARTA's scanners):
#   lad dataset build run.bag --topic-map docs/ros/lad-ros-topics.yaml --out out/ros-dataset --train test
course: test
stamps: header
scans:
- topic: /front_left/scan
- topic: /front_right/scan
- topic: /rear/scan
driver:
  topic: /joy
  linear_axis: 1
  angular_axis: 0
assistant:
  topic: /joy_assist
  angular_axis: 0
help:
  topic: /joy
  button: 0
gaze: null
intended:
  topic: /joy_intended
