# `lad reproduce --profile full`: the thesis' chapter-5 experiments at the thesis' sizes, and the chapter-4 grid.
# Against the thesis (§4.2, §5.4):
#   - demonstrations: one lap per course of 100 random goals (the thesis: "an endless list of goals ... for
#     approximately 10 minutes"), cut at 610 s: at least 10 minutes per training course per driver, unless a
#     lap reaches its last goal sooner (the report's demonstrations table gives the minutes recorded);
#   - GLAD: trained on every training sample (no cap), at most 12 epochs, patience 3, 10 seeds for drivers 1-2
#     (as the thesis) and 3 for drivers 3-5;
#   - tables 5.1/5.2: 10 laps of the whole test track 1 per driver and model, side by side with their own draws;
#     the cap is 3 × the optimal driver's longest lap there (its job runs first; its own cap is 400 s), and an
#     unfinished lap is censored at the cap and counted in every table;
#   - the remote (imperfect) demonstrator at the same sizes for drivers 1 and 2, once with the dataset's weights
#     and once with LUPI weights (privileged signal: the driver's intended, goal-aware stick);
#   - learning from corrections (not in the thesis: HG-DAgger on its takeover arbitration) for drivers 1 and 2
#     with the perfect and the remote demonstrator: round 0 is the `lad` / `lad-remote` experiment above (the
#     same jobs, run once), driving with the seed that assists best in the validation laps below (the lowest
#     validation loss, the `lad` experiment's, drives beside it), then 3 rounds, each with 1 overseen lap of track 1 per training course cut at 300 s
#     (the takeovers are the round's corrections), 2 warm-started seeds, the test laps of tables 5.1/5.2 and
#     10 more watched by the demonstrator (the burden); a round keeps round k − 1's model unless one of its
#     retrained seeds assists better in 4 laps (side by side, the same draws for every candidate) of five goals
#     of the validation course, and the closed-loop choice among every round's seeds drives those laps too
#     (4 laps, not 1: two models' paired one-lap scores differ with a spread of 0.10-0.38, as large as their
#     mean differences of 0.05-0.36, and one lap picked the worse model; docs/investigations/corrections.md);
#   - fig. 5.8: 3 seeds per training set; table 4.2: the full 14 × 11 grid on 2,000 samples (GPs and SVRs on 300)
#     of one lap per course cut at 150 s (the chapter-4 grid, not the chapter-5 models).
# `lad reproduce --profile full --dry-run` prints its size and a time estimate without running it. On a cluster
# (--executor ray) the jobs spread over every worker.
name: reproduce-full
description: The thesis' experiments (figs. 5.7, 5.8, 5.10, tables 5.1-5.3, 4.2) at the thesis' sizes (about 10 minutes of demonstrations per course, 10 laps per cell, a cap of 3x the optimal lap).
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
    collect_random_goals: 100
    collect_max_lap_time: 610
    seeds: 10
    other_seeds: 3
    epochs: 12
    patience: 3
    track: 1
    laps: 10
    max_lap_time: 400
    lap_cap_factor: 3
  lad-remote:
    kind: lad
    demonstrator: remote
    drivers: [driver-1, driver-2]
    collect_random_goals: 100
    collect_max_lap_time: 610
    seeds: 10
    other_seeds: 3
    epochs: 12
    patience: 3
    track: 1
    laps: 10
    max_lap_time: 400
    lap_cap_factor: 3
  lad-remote-lupi:
    kind: lad
    demonstrator: remote
    weighting: lupi
    lupi_signal: privileged.intended
    drivers: [driver-1, driver-2]
    collect_random_goals: 100
    collect_max_lap_time: 610
    seeds: 10
    other_seeds: 3
    epochs: 12
    patience: 3
    track: 1
    laps: 10
    max_lap_time: 400
    lap_cap_factor: 3
  corrections:
    kind: corrections
    drivers: [driver-1, driver-2]
    collect_random_goals: 100
    collect_max_lap_time: 610
    seeds: 10
    epochs: 12
    patience: 3
    track: 1
    laps: 10
    max_lap_time: 400
    lap_cap_factor: 3
    rounds: 3
    round_seeds: 2
    correction_laps: 1
    correction_max_lap_time: 300
    select_goals: [19, 5, 3, 14, 18]
    select_laps: 4
  corrections-remote:
    kind: corrections
    demonstrator: remote
    drivers: [driver-1, driver-2]
    collect_random_goals: 100
    collect_max_lap_time: 610
    seeds: 10
    epochs: 12
    patience: 3
    track: 1
    laps: 10
    max_lap_time: 400
    lap_cap_factor: 3
    rounds: 3
    round_seeds: 2
    correction_laps: 1
    correction_max_lap_time: 300
    select_goals: [19, 5, 3, 14, 18]
    select_laps: 4
  table-4.2:
    kind: reducers_grid
    max_lap_time: 150
    max_train_samples: 2000
    max_kernel_points: 300
