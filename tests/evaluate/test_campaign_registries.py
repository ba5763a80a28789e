"""The campaign's registries are core Registries, filled by the packages above the engine; the offline-LAD
settings and the process pool exist once."""

import dataclasses

import pytest

from lad.core.errors import ConfigError, NotFoundError
from lad.core.registry import Registry
from lad.evaluate.campaign import get_experiment_kind, get_job_kind, parse_spec, register_job_kind
from lad.evaluate.campaign.engine.executors import map_in_processes
from lad.evaluate.campaign.engine.experiment import EXPERIMENT_KINDS
from lad.evaluate.campaign.engine.job import JOB_KINDS
from lad.evaluate.campaign.experiments.corrections_plan import CorrectionsOptions
from lad.evaluate.campaign.experiments.learned import LadOptions, LearningOptions
from lad.evaluate.campaign.jobs.laps import ASSISTANT_LOADERS


def test_a_registry_replaces_an_entry_only_when_asked():
    things = Registry[int]("thing")
    things.register("a", 1)
    with pytest.raises(ValueError, match="already registered"):
        things.register("a", 2)
    things.register("a", 3, replace=True)
    assert things.get("a") == 3 and things.names() == ["a"]


def test_the_built_in_kinds_are_in_core_registries_once_the_package_is_imported():
    assert isinstance(JOB_KINDS, Registry) and isinstance(EXPERIMENT_KINDS, Registry)
    assert {"collect", "build_dataset", "evaluate", "train", "select_model", "oversee", "select_closed_loop",
            "generate_driver"} <= set(JOB_KINDS)
    assert {"assistive", "demonstrations", "lad", "validation_sets", "training_courses", "reducers_grid",
            "corrections"} <= set(EXPERIMENT_KINDS)
    assert "learned" in ASSISTANT_LOADERS
    assert get_job_kind("evaluate").run.__module__ == "lad.evaluate.campaign.jobs.laps"
    with pytest.raises(NotFoundError, match="known: .*assistive"):
        get_experiment_kind("no-such-kind")
    with pytest.raises(NotFoundError, match="known: .*corrections"):
        parse_spec("name: x\nexperiments:\n  a: {kind: no-such-kind}\n")


def test_a_job_kind_name_is_taken_once_unless_replaced():
    def first(ctx):
        return {}

    def second(ctx):
        return {}

    register_job_kind("registry_test_kind")(first)
    with pytest.raises(ConfigError, match="registry_test_kind"):
        register_job_kind("registry_test_kind")(second)
    register_job_kind("registry_test_kind", replace=True)(second)
    assert get_job_kind("registry_test_kind").run is second


def test_lad_and_corrections_share_the_offline_lad_settings():
    shared = {f.name for f in dataclasses.fields(LearningOptions)}
    assert issubclass(LadOptions, LearningOptions) and issubclass(CorrectionsOptions, LearningOptions)
    assert shared <= {f.name for f in dataclasses.fields(CorrectionsOptions)}
    assert CorrectionsOptions().drivers == ("driver-1", "driver-2") and CorrectionsOptions().seeds == 3
    assert LadOptions().seeds == 10 and CorrectionsOptions().references == {}
    for options, kind in ((LadOptions, "lad"), (CorrectionsOptions, "corrections")):
        with pytest.raises(ConfigError, match=f"{kind}.*demonstrator"):
            options(demonstrator="nobody")
        with pytest.raises(ConfigError, match=f"{kind}.*collect_laps"):
            options(collect_laps=0)


def _square(x: int) -> int:
    return x * x


@pytest.mark.parametrize("workers", [1, 2])
def test_the_process_pool_keeps_the_jobs_order_and_counts_their_units(workers):
    seen = []
    results = map_in_processes(_square, [(k,) for k in range(5)], workers=workers,
                               progress=lambda done, total: seen.append((done, total)), units=[2] * 5)
    assert results == [0, 1, 4, 9, 16]
    assert [d for d, _ in seen] == [2, 4, 6, 8, 10] and {t for _, t in seen} == {10}
    assert map_in_processes(_square, [], workers=workers) == []
