"""The full profile has the thesis' sizes (§4.2, §5.4), and a campaign's size can be read before it runs."""

from __future__ import annotations

from pathlib import Path

import pytest

from lad.evaluate.campaign import code_version, load_spec, parse_spec
from lad.evaluate.campaign.engine.job import topological
from lad.evaluate.campaign.engine.runner import plan_campaign
from lad.evaluate.campaign.experiments.corrections_plan import plan_rounds
from lad.evaluate.campaign.experiments.corrections_plan import round_jobs as corrections_rounds
from lad.evaluate.campaign.jobs.sizing import SAMPLE_RATE, Rates, campaign_size, reference_jobs

THESIS_SECONDS_PER_COURSE = 600  # "for approximately 10 minutes" per course (thesis §4.2)


def _lad_experiments(spec):
    return {e.name: e.options for e in spec.experiments if e.kind.name == "lad"}


def test_the_full_profile_has_the_thesis_sizes():
    spec = load_spec("reproduce-full")
    lad = _lad_experiments(spec)
    assert {o.demonstrator for o in lad.values()} == {"simulated", "remote"}
    assert {o.weighting for o in lad.values() if o.demonstrator == "remote"} == {"dataset", "lupi"}
    for name, o in lad.items():
        assert o.collect_random_goals >= 2, name  # an endless list of random goals, cut at the lap cap
        assert o.collect_laps * o.collect_max_lap_time >= THESIS_SECONDS_PER_COURSE, name
        assert o.max_train_samples == 0, name  # every model on every sample
        assert o.seeds_of("driver-1") >= 10 and o.seeds_of("driver-2") >= 10, name
        assert all(o.seeds_of(d) >= 3 for d in o.drivers), name
        assert o.laps >= 10 and o.lap_cap_factor >= 3, name
        assert o.course == "test" and not o.goals, name  # the whole track of the unseen course
    assert lad["lad"].drivers == ("driver-1", "driver-2", "driver-3", "driver-4", "driver-5")
    assert all(o.drivers == ("driver-1", "driver-2") for o in lad.values() if o.demonstrator == "remote")
    lupi = next(o for o in lad.values() if o.weighting == "lupi")
    assert lupi.lupi_signal == "privileged.intended"


@pytest.mark.parametrize(("profile", "rounds"), [("quick", 1), ("full", 3)])
def test_the_profiles_learn_from_corrections_on_their_own_offline_models(profile, rounds):
    """Requirement 5 of issue 19: drivers 1 and 2, the perfect and the remote demonstrator, 3 rounds in the full
    profile and 1 in the quick one; round 0 is the profile's own lad experiment of that demonstrator (its
    demonstrations, datasets, trainings, chosen models and test laps are jobs of it, never run twice), and drives
    with the seed chosen among those trainings on the validation course."""
    version = code_version()
    spec = load_spec(f"reproduce-{profile}")
    planned = {ctx.name: (ctx, experiment, jobs) for ctx, experiment, jobs in plan_campaign(spec, Path("."), version)}
    corrections = {n: e.options for n, (_, e, _) in planned.items() if e.kind.name == "corrections"}
    offline = _lad_experiments(spec)
    assert {o.demonstrator for o in corrections.values()} == {"simulated", "remote"}
    for name, o in corrections.items():
        assert o.drivers == ("driver-1", "driver-2") and o.rounds == rounds, name
        same = next(n for n, lad in offline.items()
                    if lad.demonstrator == o.demonstrator and lad.weighting == "dataset")
        lad = {key for key, _ in topological(planned[same][2], version)}
        ctx = planned[name][0]
        for driver, k, round_jobs, recording, _ in corrections_rounds(o, ctx):
            if k == 0:  # the lad experiment's trainings (and all they depend on), its model chosen by driving
                trains = [job for job in round_jobs if job.kind == "train"]
                assert len(trains) == o.seeds and {key for key, _ in topological(trains, version)} <= lad, driver
                assert not recording
                # the lad experiment's own model and test laps drive beside it (the selection table)
                lowest = plan_rounds(o, ctx).chosen[(driver, "validation MSE, round 0")]
                assert {key for key, _ in topological([lowest], version)} <= lad, driver
            else:  # later rounds add new trainings on the aggregated data, never round 0's again
                trains = [job for job in round_jobs if job.kind == "train"]
                assert len(trains) == o.seeds_of(k) and not {t.key_with(version) for t in trains} & lad


def test_the_size_of_a_plan_counts_its_models_samples_and_laps():
    spec = parse_spec("""
name: sized
experiments:
  lad:
    kind: lad
    drivers: [driver-1, driver-3]
    train_courses: [train-apartment, train-office]
    collect_random_goals: 20
    collect_laps: 2
    collect_max_lap_time: 50
    seeds: 3
    other_seeds: 2
    epochs: 4
    goals: [12, 1]
    laps: 4
    max_lap_time: 60
    lap_cap_factor: 3
""", "sized.yaml")
    planned = [(ctx.name, jobs) for ctx, _, jobs in plan_campaign(spec, __import__("pathlib").Path("."),
                                                                  code_version())]
    sizes = {s.kind: s for s in campaign_size(planned)}
    samples = int(2 * 2 * 50 * SAMPLE_RATE)  # two training courses × two laps × 50 s at 10 Hz
    assert sizes["train"].models == 3 + 2 and sizes["train"].samples == samples
    assert sizes["train"].sample_epochs == 5 * samples * 4
    assert sizes["collect"].jobs == 2 * 4  # two drivers × (two training courses, validation, test)
    assert sizes["collect"].driving == 8 * 2 * 50
    # optimal, two unassisted, two own models, two swapped (driver-1 is the only reference: no swap) -> 5 jobs
    evaluate = sizes["evaluate"]
    assert evaluate.laps == 4 * evaluate.jobs
    # the optimal driver's job is the reference: its cap is 60 s, the others' at most 3 × 60 s before it runs
    assert evaluate.driving == 4 * 60 + 4 * 3 * 60 * (evaluate.jobs - 1)
    assert len(reference_jobs(planned)) == 1
    # assistive laps are timed at the side-by-side rate, recordings at the one-wheelchair rate
    rates = Rates(drive=10.0, evaluate=1000.0, train=100.0)
    timed = {s.kind: s for s in campaign_size(planned, rates)}
    assert timed["evaluate"].estimate == evaluate.driving / 1000.0
    assert timed["collect"].estimate == sizes["collect"].driving / 10.0


def test_the_dry_run_prints_the_full_profile_size_and_runs_nothing(capsys, tmp_path):
    from lad.apps.cli import main

    out = tmp_path / "full"
    assert main(["reproduce", "--profile", "full", "--dry-run", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "GLAD models" in text and "samples per model" in text and "estimate: about" in text
    assert "lad-remote-lupi" in text and "18,300" in text  # 3 training courses × 610 s at 10 Hz
    assert not out.exists()
