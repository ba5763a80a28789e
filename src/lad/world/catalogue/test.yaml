# lad course 'test': map, goals [x, y, yaw] in metres and radians, and tracks.
name: test
description: A room cluttered with crates, shelving and tables; aisles down to the minimum width (20 x 20 m)
map:
  generator: cluttered_room
  seed: 2
goals:
  1: {pose: [7.1, 18.7, -1.570796], label: table}
  2: {pose: [10.375, 14.3, -1.570796], label: crates}
  3: {pose: [7.1, 1.1, 1.570796], label: shelving}
  4: {pose: [2.5, 12.4, 0.0], label: boxes}
  5: {pose: [12.9, 9.475, -3.141593], label: boxes}
  6: {pose: [13.45, 12.5, 0.0], label: shelving}
  7: {pose: [10.475, 18.75, -1.570796], label: workbench}
  8: {pose: [2.35, 7.825, 0.0], label: narrow aisle}
  9: {pose: [1.75, 2.75, -3.141593], label: cabinet on the west wall}
  10: {pose: [18.25, 4.5, 0.0], label: cabinet on the east wall}
  11: {pose: [1.65, 18.35, -0.785398], label: north-west corner}
  12: {pose: [18.35, 1.65, 2.356194], label: south-east corner}
tracks:
  1: [12, 1, 8, 7, 9, 11, 6, 4, 3, 10]
  2: [4, 7, 12, 11, 3, 6, 8, 5, 9, 1]
