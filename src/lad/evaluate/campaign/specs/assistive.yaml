# Thesis §5.4.3-5.4.4 with the built-in assistants: five drivers with five disabilities, unassisted, with the
# perfect (simulated) assistant and with the imperfect remote one, 5 laps each on the unseen test course;
# tables 5.1/5.2 style per driver (thesis values beside ours for drivers 1 and 2) and a fig. 5.10-style plot.
name: assistive
description: Five disabled drivers × {no assistance, the perfect assistant, the remote assistant} × 5 laps on the test course, track 1.
seed: 0
wheelchair: arta
experiments:
  assistive:
    kind: assistive
    course: test
    track: 1
    drivers: [driver-1, driver-2, driver-3, driver-4, driver-5]
    assistants: [none, simulated, remote]
    optimal: true
    laps: 5
    seeds: 1
    help_policy: always
    max_lap_time: 600
