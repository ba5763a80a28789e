"""The corrections experiment's round 0 is the lad experiment: with the same settings, every job of ``lad``
(collects, dataset, trainings, model choice, test laps) is one of ``corrections``' jobs, so a campaign with both
runs them once; later rounds aggregate every earlier round's corrections."""

from lad.evaluate.campaign import code_version, parse_spec
from lad.evaluate.campaign.engine.job import topological
from lad.evaluate.campaign.engine.runner import plan_campaign

SHARED = """
    drivers: [driver-1, driver-2]
    demonstrator: remote
    train_courses: [train-apartment, train-office]
    collect_max_lap_time: 30
    collect_help_policy: always
    seeds: 2
    epochs: 2
    patience: 2
    goals: [12, 1]
    laps: 2
    max_lap_time: 60
    lap_cap_factor: 1.2
"""
SPEC = f"""
name: shared
seed: 4
experiments:
  lad:
    kind: lad
    other_seeds: 2
    personalisation: [driver-1]  # (table 5.3's swaps are the lad experiment's own){SHARED}
  corrections:
    kind: corrections
    rounds: 2
    round_seeds: 1{SHARED}
"""


def test_round_zero_is_the_lad_experiment_and_rounds_aggregate(tmp_path):
    version = code_version()
    planned = plan_campaign(parse_spec(SPEC, "shared.yaml"), tmp_path, version)
    (_, _, lad), (_, _, corrections) = planned
    lad_keys = {key for key, _ in topological(lad, version)}
    ours = dict(topological(corrections, version))
    assert lad_keys <= set(ours)
    datasets = [job for job in ours.values() if job.kind == "build_dataset"]
    per_driver = {}
    for job in datasets:
        driver = next(iter(job.deps.values())).params["drivers"][0]
        per_driver.setdefault(driver, []).append(job)
    trains = [job for job in ours.values() if job.kind == "train"]
    for jobs in per_driver.values():
        jobs.sort(key=lambda job: len(job.deps))
        assert [sum(dep.kind == "oversee" for dep in job.deps.values()) for job in jobs] == [0, 2, 4]
        # round 0 trains the lad experiment's 2 seeds, every later round round_seeds = 1
        assert [sum(t.deps["dataset"].key_with(version) == job.key_with(version) for t in trains)
                for job in jobs] == [2, 1, 1]
        for earlier, later in zip(jobs, jobs[1:], strict=False):  # every earlier source stays in
            assert {d.key_with(version) for d in earlier.deps.values()} <= {d.key_with(version)
                                                                             for d in later.deps.values()}
    oversee = [job for job in ours.values() if job.kind == "oversee" and job.params["record"]]
    assert {job.params["round"] for job in oversee} == {1, 2}
    assert all(job.params["demonstrator"] == "remote" for job in oversee)


def test_lad_corrections_run_keeps_only_the_corrections_experiments(tmp_path):
    """`lad corrections run reproduce-full` runs the profile's corrections and what they need, not the profile."""
    from lad.apps.corrections_cli import corrections_only

    spec = parse_spec(SPEC, "shared.yaml")
    only = corrections_only(spec)
    assert [e.name for e in only.experiments] == ["corrections"] and only.name == "shared-corrections"
    assert only.experiments[0].options == spec.experiments[1].options
    assert parse_spec(only.text, "again.yaml").experiments == only.experiments  # what RUN/spec.yaml will hold
    version = code_version()
    (_, _, ours), = plan_campaign(only, tmp_path, version)
    (_, _, lad), (_, _, corrections) = plan_campaign(spec, tmp_path, version)
    assert {k for k, _ in topological(ours, version)} == {k for k, _ in topological(corrections, version)}
