# lad course 'train-apartment': map, goals [x, y, yaw] in metres and radians, and tracks.
name: train-apartment
description: 'A flat: hall, living room, kitchen, bedrooms, bathroom and study (16 x 12 m)'
map:
  generator: apartment
  seed: 0
goals:
  1: {pose: [14.75, 5.5, 0.0], label: entrance}
  2: {pose: [1.25, 5.5, -3.141593], label: end of the hall}
  3: {pose: [14.8, 7.6, 1.570796], label: living room}
  4: {pose: [10.75, 9.85, 1.570796], label: 'sofa, living room'}
  5: {pose: [4.45, 7.6, 1.570796], label: kitchen}
  6: {pose: [2.45, 9.5, 0.0], label: 'dining table, kitchen'}
  7: {pose: [14.0, 3.4, -1.570796], label: bedroom}
  8: {pose: [8.95, 3.4, -1.570796], label: bedroom}
  9: {pose: [6.75, 3.4, -1.570796], label: bathroom}
  10: {pose: [2.1, 3.4, -1.570796], label: study}
tracks:
  1: [10, 1, 2, 7, 5, 4, 9, 3, 6, 8]
  2: [4, 6, 8, 10, 1, 5, 7, 9, 3, 2]
