# `lad reproduce --profile full`: the thesis' chapter-5 experiments and the chapter-4 grid at sizes measured to run
# in about half an hour on two cores (docs/benchmarks.md). Against the thesis:
#   - demonstrations: one lap of track 1 per course, cut at 150 s (the thesis drove whole laps);
#   - GLAD: at most 12 epochs, patience 3, at most 2,000 training samples per model;
#   - tables 5.1/5.2: 10 training seeds for drivers 1 and 2 (as the thesis), 2 for drivers 3-5; 5 laps of the
#     whole test track 1 per driver and assistant (as the thesis), cut at 400 s;
#   - fig. 5.8: 3 seeds per training set; table 4.2: the full 14 × 11 grid on 2,000 samples (GPs and SVRs on 300);
#   - the remote demonstrator: drivers 1 and 2, 3 seeds each.
# On a cluster (--executor ray) raise seeds, epochs and lap times: the jobs spread over every worker.
name: reproduce-full
description: The thesis' experiments (figs. 5.7, 5.8, 5.10, tables 5.1-5.3, 4.2) at the full profile's size.
seed: 0
wheelchair: arta
experiments:
  fig-5.7:
    kind: validation_sets
    course: train-corridor
    laps: 2
    max_lap_time: 150
    epochs: 20
  fig-5.8:
    kind: training_courses
    courses: [train-corridor, train-office, train-apartment]
    max_lap_time: 70
    seeds: 3
    epochs: 12
    patience: 3
  lad:
    kind: lad
    drivers: [driver-1, driver-2, driver-3, driver-4, driver-5]
    collect_max_lap_time: 150
    seeds: 10
    other_seeds: 2
    epochs: 12
    patience: 3
    max_train_samples: 2000
    track: 1
    laps: 5
    max_lap_time: 400
  lad-remote:
    kind: lad
    demonstrator: remote
    drivers: [driver-1, driver-2]
    collect_max_lap_time: 150
    seeds: 3
    other_seeds: 1
    epochs: 12
    patience: 3
    max_train_samples: 2000
    track: 1
    laps: 5
    max_lap_time: 400
  table-4.2:
    kind: reducers_grid
    max_lap_time: 150
    max_train_samples: 2000
    max_kernel_points: 300
