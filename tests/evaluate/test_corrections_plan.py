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


def _laps(lap_time: float) -> dict:
    """An evaluate job's value: two finished laps of ``lap_time`` [s], the other metrics fixed."""
    lap = {"finished": True, "lap_time": lap_time, "path_distance": 0.1, "escape_fraction": 0.2,
           "interventions": 1.0}
    return {"laps": [{"lap": b + 1, **lap} for b in range(2)], "max_lap_time": 400.0}


def _accept(tmp_path, job, lap_times: dict[str, float]):
    """Run a round's accepting job on made-up results: each model a run directory naming itself, each laps
    dependency two laps of the given lap time (the unassisted driver's 200 s)."""
    from lad.evaluate.campaign.engine.job import JobContext, JobResult, get_job_kind

    inputs = {"none": JobResult("none", _laps(200.0), tmp_path)}
    for name, lap_time in lap_times.items():
        run = tmp_path / name / "run"
        run.mkdir(parents=True, exist_ok=True)
        (run / "name").write_text(name)
        inputs[f"model-{name}"] = JobResult(name, {"run": "run", "seed": 1, "best_validation": 0.1}, tmp_path / name)
        inputs[f"laps-{name}"] = JobResult(name, _laps(lap_time), tmp_path)
    assert set(inputs) == set(job.deps)
    workdir = tmp_path / f"chooser-{len(list(tmp_path.iterdir()))}"
    workdir.mkdir()
    value = get_job_kind(job.kind).run(JobContext({}, inputs, workdir, seed=0))
    assert (workdir / "run" / "name").read_text() == value["chosen"]
    return value["chosen"]


def test_a_round_keeps_the_previous_model_unless_a_retrained_one_assists_better(tmp_path):
    """Round k's model is the best on the validation course's closed-loop laps among round k − 1's model and
    round k's retrained seeds: it is what round k + 1 warm-starts from and is watched with, and what round k's
    test laps drive; the previous model's laps there have the candidates' parameters (the same draws)."""
    from lad.evaluate.campaign.engine.experiment import ExperimentContext
    from lad.evaluate.campaign.experiments.corrections_plan import plan_rounds
    from lad.evaluate.campaign.jobs.oversee import PREVIOUS

    spec = parse_spec(SPEC, "shared.yaml")
    o = spec.experiments[1].options
    ctx = ExperimentContext("corrections", spec.seed, spec.wheelchair, tmp_path, lambda job: None)
    p = plan_rounds(o, ctx)
    version = code_version()
    for driver in o.drivers:
        for k in (1, 2):
            job = p.models[(driver, k)]
            assert job.deps[f"model-{PREVIOUS}"] is p.models[(driver, k - 1)]
            assert job.deps[f"laps-{PREVIOUS}"].params == p.select[(driver, k, 0)].params
            assert job.deps[f"laps-{PREVIOUS}"].deps["model"] is p.models[(driver, k - 1)]
            assert [job.deps[f"model-seed-{s:02d}"] for s in range(o.seeds_of(k))] == p.trains[(driver, k)]
            assert all(t.deps["init"] is p.models[(driver, k - 1)] for t in p.trains[(driver, k)])
            assert p.laps[(driver, f"LAD r{k}")].deps["model"] is job
            assert p.burden[(driver, k)].deps["model"] is job
            if k < o.rounds:
                assert all(c.deps["model"].key_with(version) == job.key_with(version)
                           for c in p.corrections[(driver, k + 1)])
    job = p.models[("driver-1", 1)]
    assert _accept(tmp_path, job, {PREVIOUS: 150.0, "seed-00": 170.0}) == PREVIOUS  # drives worse: kept
    assert _accept(tmp_path, job, {PREVIOUS: 150.0, "seed-00": 130.0}) == "seed-00"  # drives better: replaced
    assert _accept(tmp_path, job, {PREVIOUS: 150.0, "seed-00": 150.0}) == PREVIOUS  # no better: kept


def test_round_zero_drives_the_seed_that_assists_best_on_the_validation_course(tmp_path):
    """Round 0's model is the closed-loop choice among round 0's seeds on the validation laps each seed drives (the
    laps the selection table runs anyway): round 1 warm-starts from it and is watched with it, and round 0's test
    laps drive it; the lad experiment's lowest-validation-loss seed drives the test laps beside it."""
    from lad.evaluate.campaign.engine.experiment import ExperimentContext
    from lad.evaluate.campaign.experiments.corrections_plan import ROUND_0_CHOICES, plan_rounds

    spec = parse_spec(SPEC, "shared.yaml")
    o = spec.experiments[1].options
    ctx = ExperimentContext("corrections", spec.seed, spec.wheelchair, tmp_path, lambda job: None)
    p = plan_rounds(o, ctx)
    version = code_version()
    (_, _, lad), _ = plan_campaign(spec, tmp_path, version)
    lad_jobs = dict(topological(lad, version))
    for driver in o.drivers:
        job = p.models[(driver, 0)]
        assert job.kind == "select_closed_loop"
        assert job.deps["none"] is p.select_none[driver]
        assert [job.deps[f"model-seed-{s:02d}"] for s in range(o.seeds)] == p.trains[(driver, 0)]
        assert [job.deps[f"laps-seed-{s:02d}"] for s in range(o.seeds)] == [p.select[(driver, 0, s)]
                                                                             for s in range(o.seeds)]
        assert p.laps[(driver, "LAD r0")].deps["model"] is job
        assert p.burden[(driver, 0)].deps["model"] is job
        assert all(t.deps["init"] is job for t in p.trains[(driver, 1)])
        assert all(c.deps["model"] is job for c in p.corrections[(driver, 1)])
        assert p.models[(driver, 1)].deps["model-previous"] is job
        lowest, loop = (p.chosen[(driver, how)] for how in ROUND_0_CHOICES)
        assert lowest.deps["model"].kind == "select_model"
        assert lowest.key_with(version) in lad_jobs  # the lad experiment's own test laps
        assert loop.key_with(version) == p.laps[(driver, "LAD r0")].key_with(version)  # run once
    job = p.models[("driver-1", 0)]
    assert _accept(tmp_path, job, {"seed-00": 170.0, "seed-01": 130.0}) == "seed-01"
    assert _accept(tmp_path, job, {"seed-00": 130.0, "seed-01": 170.0}) == "seed-00"
