# lad course 'validation': map, goals [x, y, yaw] in metres and radians, and tracks.
name: validation
description: A loop of hallways around a block of rooms, more rooms outside it (20 x 20 m)
map:
  generator: hallway_loop
  seed: 0
goals:
  1: {pose: [8.05, 6.9, 1.570796], label: meeting room}
  2: {pose: [12.0, 6.9, 1.570796], label: office}
  3: {pose: [9.15, 12.35, -1.570796], label: waiting room}
  4: {pose: [11.9, 12.35, -1.570796], label: office}
  5: {pose: [5.6, 2.4, -1.570796], label: meeting room}
  6: {pose: [9.7, 2.4, -1.570796], label: waiting room}
  7: {pose: [13.55, 2.4, -1.570796], label: waiting room}
  8: {pose: [17.05, 5.7, 0.0], label: waiting room}
  9: {pose: [17.05, 10.05, 0.0], label: office}
  10: {pose: [17.05, 14.9, 0.0], label: lab}
  11: {pose: [6.85, 17.15, 1.570796], label: store room}
  12: {pose: [10.05, 17.15, 1.570796], label: waiting room}
  13: {pose: [14.05, 17.15, 1.570796], label: meeting room}
  14: {pose: [3.05, 4.6, -3.141593], label: office}
  15: {pose: [3.05, 9.35, -3.141593], label: meeting room}
  16: {pose: [3.05, 13.0, -3.141593], label: lab}
  17: {pose: [5.375, 4.65, 0.0], label: south-west corner}
  18: {pose: [14.775, 4.65, 1.570796], label: south-east corner}
  19: {pose: [14.775, 14.75, -3.141593], label: north-east corner}
  20: {pose: [5.375, 14.75, -1.570796], label: north-west corner}
tracks:
  1: [19, 5, 3, 14, 18, 4, 20, 6, 11, 8, 12, 1, 7, 15, 9, 13, 17, 16, 2, 10]
  2: [13, 2, 10, 15, 19, 14, 4, 6, 11, 1]
