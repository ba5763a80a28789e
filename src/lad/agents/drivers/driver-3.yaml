# A built-in driver of lad's catalogue (lad disability list); the same format as any disability file.
# scale: lad disability calibrate driver-3 --ratio 2.0 --laps 2 --tolerance 0.05 --initial-scale 0.6
name: driver-3
description: weak right turns and a jittery hand (Erb-palsy-like, thesis ch. 4)
scale: 0.9355
components:
  - {kind: right-turn, strength: 0.7}
  - {kind: noise, linear_std: 0.05, angular_std: 0.15}
