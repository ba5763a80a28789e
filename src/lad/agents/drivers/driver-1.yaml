# A built-in driver of lad's catalogue (lad disability list); the same format as any disability file.
# scale: lad disability calibrate driver-1 --ratio 2.0 --laps 2 --max-evaluations 8
name: driver-1
description: overshoots forward-left turns (Perlin distortion, fig. 5.3 left)
scale: 0.5893
components:
  - {kind: perlin, base: 1, amplitude: 0.8}
  - {kind: noise, linear_std: 0.02, angular_std: 0.05}
