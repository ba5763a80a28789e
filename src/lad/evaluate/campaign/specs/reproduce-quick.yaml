# `lad reproduce --profile quick` (what `make demo` runs): every table and figure of the full profile, at a size
# that runs in a few minutes on two cores. The subset, against the full profile (reproduce-full.yaml):
#   - demonstrations: laps cut at 60 s (full: 150 s); fig. 5.8 laps at 40 s;
#   - GLAD: at most 6 epochs (full: 12), 3 seeds for drivers 1 and 2 (full: 10), 2 for fig. 5.8 (full: 3);
#   - tables 5.1/5.2/5.3 and fig. 5.10: drivers 1 and 2 only (full: five drivers), 3 laps (full: 10) of the first
#     leg of the test track, goal 12 to goal 1 (full: the whole track 1), cut at 7 × the optimal driver's longest
#     lap there (full: 3 ×) — the optimal driver takes about 33 s on this short leg, driver-1 about 95-140 s and
#     driver-2 about 200 s unassisted, so 3 × would censor nearly every unassisted lap; unfinished laps are
#     censored at the cap and counted, as in the full profile;
#   - the remote demonstrator: 2 seeds (full: 10), with the dataset's weights and with LUPI weights;
#   - learning from corrections for drivers 1 and 2, the perfect and the remote demonstrator: round 0 is the
#     `lad` / `lad-remote` experiment above (its jobs, run once) and 1 round (full: 3), each with 1 overseen lap
#     of track 1 per training course cut at 60 s (full: 300 s), 1 warm-started seed (full: 2), the test leg's
#     3 laps and 3 more watched by the demonstrator; the closed-loop choice drives 1 lap of the validation
#     course's first three goals per candidate (full: five);
#   - table 4.2: 5 reducers × 5 models (full: the thesis' 14 × 11) on 1,500 samples (full: 2,000).
# Its numbers show the pipeline and the direction of the effects; the full profile is the reproduction.
name: reproduce-quick
description: The thesis' experiments (figs. 5.7, 5.8, 5.10, tables 5.1-5.3, 4.2) at the quick profile's size (a documented subset, minutes on two cores).
seed: 0
wheelchair: arta
experiments:
  fig-5.7:
    kind: validation_sets
    course: train-apartment
    laps: 1
    max_lap_time: 60
    epochs: 8
  fig-5.8:
    kind: training_courses
    courses: [train-corridor, train-office, train-apartment]
    max_lap_time: 40
    seeds: 2
    epochs: 6
    patience: 3
  lad:
    kind: lad
    drivers: [driver-1, driver-2]
    collect_max_lap_time: 60
    seeds: 3
    other_seeds: 1
    epochs: 6
    patience: 3
    goals: [12, 1]
    laps: 3
    max_lap_time: 120
    lap_cap_factor: 7
  lad-remote:
    kind: lad
    demonstrator: remote
    drivers: [driver-1, driver-2]
    collect_max_lap_time: 60
    seeds: 2
    other_seeds: 1
    epochs: 6
    patience: 3
    goals: [12, 1]
    laps: 3
    max_lap_time: 120
    lap_cap_factor: 7
  lad-remote-lupi:
    kind: lad
    demonstrator: remote
    weighting: lupi
    drivers: [driver-1, driver-2]
    collect_max_lap_time: 60
    seeds: 2
    other_seeds: 1
    epochs: 6
    patience: 3
    goals: [12, 1]
    laps: 3
    max_lap_time: 120
    lap_cap_factor: 7
  corrections:
    kind: corrections
    drivers: [driver-1, driver-2]
    collect_max_lap_time: 60
    seeds: 3
    epochs: 6
    patience: 3
    goals: [12, 1]
    laps: 3
    max_lap_time: 120
    lap_cap_factor: 7
    rounds: 1
    round_seeds: 1
    correction_max_lap_time: 60
    select_goals: [19, 5, 3]
    select_laps: 1
  corrections-remote:
    kind: corrections
    demonstrator: remote
    drivers: [driver-1, driver-2]
    collect_max_lap_time: 60
    seeds: 2
    epochs: 6
    patience: 3
    goals: [12, 1]
    laps: 3
    max_lap_time: 120
    lap_cap_factor: 7
    rounds: 1
    round_seeds: 1
    correction_max_lap_time: 60
    select_goals: [19, 5, 3]
    select_laps: 1
  table-4.2:
    kind: reducers_grid
    reducers: [full, subsample-16, none, pca-90, autoencoder-16]
    models: [linear, ridge, gp-matern32, random-forest, gradient-boosting]
    max_lap_time: 60
    max_train_samples: 1500
    max_kernel_points: 300
