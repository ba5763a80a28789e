# The smallest campaign with every experiment of `lad reproduce` (the test suite runs it on both executors):
# laps of seconds, two epochs, two drivers; assistive laps cut at 1.2 × the optimal driver's lap. Its numbers
# show that the pipeline works, not what LAD achieves.
# The driver asks for help all the time while recording, so that every set has help samples to score.
name: reproduce-tiny
description: Every experiment of lad reproduce on laps of a few seconds (the test suite's profile).
seed: 0
wheelchair: arta
experiments:
  fig-5.7:
    kind: validation_sets
    course: train-apartment
    laps: 1
    max_lap_time: 12
    help_policy: always
    epochs: 3
  fig-5.8:
    kind: training_courses
    courses: [train-apartment, train-office]
    max_lap_time: 8
    help_policy: always
    seeds: 2
    epochs: 2
    patience: 2
  lad:
    kind: lad
    drivers: [driver-1, driver-2]
    train_courses: [train-apartment]
    collect_max_lap_time: 12
    collect_help_policy: always
    seeds: 2
    other_seeds: 1
    epochs: 2
    patience: 2
    goals: [12, 1]
    laps: 2
    max_lap_time: 60
    lap_cap_factor: 1.2
  lad-remote:
    kind: lad
    demonstrator: remote
    drivers: [driver-1, driver-2]
    train_courses: [train-apartment]
    collect_max_lap_time: 12
    collect_help_policy: always
    seeds: 1
    other_seeds: 1
    epochs: 2
    patience: 2
    goals: [12, 1]
    laps: 2
    max_lap_time: 60
    lap_cap_factor: 1.2
  lad-remote-lupi:
    kind: lad
    demonstrator: remote
    weighting: lupi
    drivers: [driver-1, driver-2]
    train_courses: [train-apartment]
    collect_max_lap_time: 12
    collect_help_policy: always
    seeds: 1
    other_seeds: 1
    epochs: 2
    patience: 2
    goals: [12, 1]
    laps: 2
    max_lap_time: 60
    lap_cap_factor: 1.2
  table-4.2:
    kind: reducers_grid
    reducers: [full, pca-90]
    models: [linear, ridge]
    train_courses: [train-apartment]
    max_lap_time: 12
    help_policy: always
    max_train_samples: 300
