# Learning from corrections on laps of a few seconds: round 0 (offline LAD) and one correction round for one
# driver with the perfect demonstrator, two seeds of two epochs. Its numbers show that the rounds work, not
# what learning from corrections achieves (see the issue's targets, which need the full sizes).
name: corrections-tiny
description: One round of learning from corrections on short laps (the test suite runs it on both executors).
seed: 0
wheelchair: arta
experiments:
  corrections:
    kind: corrections
    drivers: [driver-1]
    demonstrator: simulated
    rounds: 1
    train_courses: [train-apartment]
    collect_max_lap_time: 30
    collect_help_policy: always
    correction_max_lap_time: 30
    seeds: 2
    epochs: 2
    patience: 2
    goals: [12, 1]
    laps: 2
    max_lap_time: 60
    lap_cap_factor: 1.2
    select_goals: [1, 2]
    select_laps: 1
