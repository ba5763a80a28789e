name: investigate-fig-5.8
description: Fig. 5.8 as in the full profile but laps of 150 s instead of 70 s and 6 seeds (investigating the disagreement with the thesis).
seed: 0
wheelchair: arta
experiments:
  fig-5.8:
    kind: training_courses
    courses: [train-corridor, train-office, train-apartment]
    max_lap_time: 150
    seeds: 6
    epochs: 12
    patience: 3
