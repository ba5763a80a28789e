# A built-in driver of lad's catalogue (lad disability list); the same format as any disability file.
# The tremor is at 6 Hz rather than 5 Hz: 5 Hz is the Nyquist frequency of the 10 Hz control loop.
# scale: lad disability calibrate driver-4 --ratio 2.0 --laps 2 --tolerance 0.08 --initial-scale 0.54
name: driver-4
description: 6 Hz tremor strongest at rest, mild distortion (Parkinson-like, ch. 3)
scale: 0.54
components:
  - {kind: tremor, frequency_hz: 6.0, amplitude: 0.12, rest_gain: 3.0, linear_fraction: 0.5}
  - {kind: perlin, base: 13, amplitude: 0.4}
