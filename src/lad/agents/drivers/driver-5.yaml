# A built-in driver of lad's catalogue (lad disability list); the same format as any disability file.
# scale: lad disability calibrate driver-5 --ratio 2.0 --laps 2 --tolerance 0.08 --initial-scale 0.5
name: driver-5
description: strong, busy distortion and a very noisy hand (Perlin + white noise)
scale: 0.5
components:
  - {kind: perlin, base: 6, amplitude: 0.9, input_scale: 1.5}
  - {kind: noise, linear_std: 0.05, angular_std: 0.2}
