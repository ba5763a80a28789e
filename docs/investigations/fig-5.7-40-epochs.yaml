name: investigate-fig-5.7
description: Fig. 5.7 as in the full profile but 40 epochs (investigating the disagreement with the thesis).
seed: 0  # also run with seed: 1 and seed: 2 (each seed gives its own demonstrations and training)
wheelchair: arta
experiments:
  fig-5.7:
    kind: validation_sets
    course: train-corridor
    laps: 2
    max_lap_time: 150
    epochs: 40
