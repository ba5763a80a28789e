# A campaign small enough for the test suite: every stage once, on short laps.
name: tiny
description: Every built-in stage once on short laps (the test suite runs it on both executors).
seed: 0
wheelchair: arta
experiments:
  demonstrations:
    kind: demonstrations
    courses: [train-corridor]
    random_goals: 2
    drivers: [driver-1]
    assistants: [simulated]
    laps: 1
    max_lap_time: 15
  assistive:
    kind: assistive
    course: test
    goals: [12, 1]
    drivers: [driver-1]
    assistants: [none, simulated]
    laps: 2
    max_lap_time: 40
