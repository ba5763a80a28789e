# lad course 'train-corridor': map, goals [x, y, yaw] in metres and radians, and tracks.
name: train-corridor
description: Offices, labs, meeting and store rooms off two corridors joined by a third (20 x 20 m)
map:
  generator: corridor_rooms
  seed: 0
goals:
  1: {pose: [1.2, 3.6, -1.570796], label: meeting room}
  2: {pose: [5.35, 3.6, -1.570796], label: store room}
  3: {pose: [10.35, 3.6, -1.570796], label: store room}
  4: {pose: [13.35, 3.6, -1.570796], label: meeting room}
  5: {pose: [18.05, 3.6, -1.570796], label: waiting room}
  6: {pose: [18.05, 5.85, -1.570796], label: door of waiting room}
  7: {pose: [6.0, 8.25, 1.570796], label: waiting room}
  8: {pose: [3.35, 9.1, -1.570796], label: 'sofa, waiting room'}
  9: {pose: [10.15, 8.25, 1.570796], label: waiting room}
  10: {pose: [13.45, 8.25, 1.570796], label: lab}
  11: {pose: [18.5, 8.25, 1.570796], label: meeting room}
  12: {pose: [3.15, 15.15, 1.570796], label: meeting room}
  13: {pose: [5.35, 15.15, 1.570796], label: store room}
  14: {pose: [7.1, 18.25, 1.570796], label: 'shelf, store room'}
  15: {pose: [10.65, 15.15, 1.570796], label: office}
  16: {pose: [13.85, 15.15, 1.570796], label: office}
  17: {pose: [17.15, 15.15, 1.570796], label: lab}
  18: {pose: [18.75, 12.875, 0.0], label: end of corridor B}
  19: {pose: [1.25, 5.925, 1.570796], label: foot of the cross corridor}
tracks:
  1: [3, 16, 9, 8, 6, 15, 10, 7, 17, 13, 2, 14, 18, 4, 1, 12, 5, 19, 11]
  2: [15, 8, 6, 13, 1, 5, 7, 11, 19, 16]
