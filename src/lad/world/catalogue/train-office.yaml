# lad course 'train-office': map, goals [x, y, yaw] in metres and radians, and tracks.
name: train-office
description: 'Open-plan office: desk islands, cabinets and a row of side rooms (20 x 20 m)'
map:
  generator: open_office
  seed: 0
goals:
  1: {pose: [17.6, 16.6, 1.570796], label: copy room}
  2: {pose: [12.9, 16.6, 1.570796], label: meeting room}
  3: {pose: [10.65, 16.6, 1.570796], label: kitchenette}
  4: {pose: [10.5, 18.15, 1.570796], label: 'counter, kitchenette'}
  5: {pose: [1.2, 16.6, 1.570796], label: manager's office}
  6: {pose: [15.1, 3.7, 1.570796], label: open space}
  7: {pose: [9.75, 1.8, 1.570796], label: desk island}
  8: {pose: [4.9, 1.8, 1.570796], label: desk island}
  9: {pose: [17.1, 7.75, -3.141593], label: plant trough}
  10: {pose: [9.75, 9.65, -1.570796], label: desk island}
  11: {pose: [2.6, 7.75, 0.0], label: project table}
  12: {pose: [15.1, 13.55, -1.570796], label: standing table}
  13: {pose: [4.9, 13.4, -1.570796], label: lounge sofas}
  14: {pose: [1.95, 12.55, -3.141593], label: printer}
  15: {pose: [18.3, 3.45, 0.0], label: cabinets}
  16: {pose: [3.0, 1.75, -1.570796], label: water cooler}
tracks:
  1: [3, 7, 9, 14, 1, 8, 13, 2, 16, 4, 11, 6, 12, 5, 15, 10]
  2: [1, 15, 5, 12, 11, 3, 8, 2, 7, 13]
