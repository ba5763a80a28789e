# A built-in driver of lad's catalogue (lad disability list); the same format as any disability file.
# scale: lad disability calibrate driver-2 --ratio 2.0 --laps 2 --tolerance 0.05 --initial-scale 0.6
name: driver-2
description: pulls to the right when driving straight (Perlin, fig. 5.3 right)
scale: 0.5555
components:
  - {kind: perlin, base: 2, amplitude: 0.9}
  - {kind: noise, linear_std: 0.02, angular_std: 0.05}
