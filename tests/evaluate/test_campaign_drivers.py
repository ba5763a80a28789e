"""Campaign drivers beyond the catalogue: a disability file and a generated population, each in an assistive
experiment (fig. 5.10), on a short lap."""

from __future__ import annotations

import pytest

from lad.agents.disability_generator import generate_character
from lad.agents.disability_yaml import save_disability
from lad.core.errors import ConfigError
from lad.evaluate.campaign import JobStore, parse_spec, run_campaign
from lad.evaluate.campaign.jobs.drivers import resolve_drivers

SPEC = """
name: own-drivers
seed: 1
experiments:
  files:
    kind: assistive
    course: test
    goals: [12, 1]
    drivers: [{file}]
    assistants: [none]
    optimal: false
    laps: 1
    max_lap_time: 40
  population:
    kind: assistive
    course: test
    goals: [12, 1]
    drivers: {{generate: {{count: 2, seed: 40, kinds: [perlin, noise]}}}}
    assistants: [none]
    optimal: false
    laps: 1
    max_lap_time: 40
"""


def test_a_file_and_generated_drivers_drive_in_a_campaign(tmp_path):
    path = save_disability(tmp_path / "anna.yaml", generate_character(3, kinds=("right-turn", "noise")), scale=0.8)
    out = tmp_path / "campaign"
    summary = run_campaign(parse_spec(SPEC.format(file=path)), out, executor="local", workers=1)
    assert summary.jobs == 1 + 2 + 2  # one evaluate for the file; per generated driver a generate + an evaluate
    store = JobStore(out)
    values = [store.load(key).value for key in store.finished_keys()]
    generated = sorted(v["disability"]["name"] for v in values if "disability" in v)
    assert generated == ["generated-40", "generated-41"]
    laps = [lap for v in values if "laps" in v for lap in v["laps"]]
    assert len(laps) == 3 and all(lap["lap_time"] is None or lap["lap_time"] > 0 for lap in laps)
    report = (out / "report.md").read_text()
    for label in ("anna", "generated-40", "generated-41"):
        assert label in report
    assert "Generated drivers" in report and "not calibrated" in report


def test_an_edited_file_reruns_its_jobs(tmp_path):
    path = save_disability(tmp_path / "anna.yaml", generate_character(3), scale=0.8)
    first = resolve_drivers([str(path)], "spec").documents["anna"]
    save_disability(path, generate_character(3), scale=0.5)
    assert resolve_drivers([str(path)], "spec").documents["anna"] != first


@pytest.mark.parametrize(("drivers", "field"), [
    ({"generate": {"seed": 1}}, "count"),
    ({"generate": {"count": 2, "severity": [2.4, 1.6]}}, "severity"),
    ({"generate": {"count": 2, "colour": 1}}, "colour"),
    ({"generate": {"count": 2, "kinds": ["wobble"]}}, "kinds"),
    ({"make": {}}, "drivers"),
])
def test_bad_populations_name_the_key(drivers, field):
    with pytest.raises(ConfigError) as error:
        resolve_drivers(drivers, "spec")
    assert error.value.field == field


def test_population_targets_are_spread_over_the_range():
    drivers = resolve_drivers({"generate": {"count": 5, "seed": 7, "severity": [1.6, 2.4]}}, "spec")
    assert drivers.labels == tuple(f"generated-{s}" for s in range(7, 12))
    assert drivers.generated.targets() == [1.6, 1.8, 2.0, 2.2, 2.4]
    jobs = drivers.generate_jobs()
    assert [j.params["severity"] for j in jobs.values()] == [1.6, 1.8, 2.0, 2.2, 2.4]


def test_a_population_outside_assistive_experiments_is_refused():
    spec = """
experiments:
  demos:
    kind: demonstrations
    courses: [test]
    drivers: {generate: {count: 2}}
"""
    with pytest.raises(ConfigError, match="assistive experiments") as error:
        parse_spec(spec)
    assert error.value.field == "drivers"


@pytest.mark.slow
def test_a_calibrated_generated_driver_carries_the_severity_its_disability_has(tmp_path):
    from lad.agents.disability_yaml import disability_from_dict
    from lad.evaluate.campaign.engine.job import JobContext
    from lad.evaluate.campaign.jobs.drivers import generate_driver
    from lad.evaluate.severity import mean_ratio, measure_severity

    params = {"seed": 5, "kinds": ["perlin", "noise", "right-turn", "tremor"], "name": "generated-5",
              "severity": 2.0, "laps": 1, "courses": ["train-office"], "tolerance": 0.05, "max_evaluations": 1,
              "cap_factor": 4.0}
    value = generate_driver(JobContext(params=params, inputs={}, workdir=tmp_path, seed=0))
    calibration = value["calibration"]
    assert value["scale"] == 0.6 and calibration["target_ratio"] == 2.0 and calibration["n"] >= 2
    disability = disability_from_dict(value["disability"])
    assert disability.components == generate_character(5).scaled(0.6).components
    again = measure_severity(disability, ["train-office"], 1, seed=0, workers=1)
    assert mean_ratio(again) == pytest.approx(calibration["ratio"], abs=1e-4)


def test_study_stimuli_cache_follows_a_disability_files_contents(tmp_path):
    from lad.evaluate.study.stimuli import StimulusSpec

    path = save_disability(tmp_path / "anna.yaml", generate_character(3), scale=0.8)
    first = StimulusSpec(driver=str(path)).key()
    save_disability(path, generate_character(3), scale=0.5)
    assert StimulusSpec(driver=str(path)).key() != first
    assert StimulusSpec().key() == "9478a1485b"  # a catalogue driver's cache keeps its name
