"""Evaluation campaigns: experiments expand into a graph of jobs (collect → build dataset → train → evaluate),
each cached on disk by a hash of its inputs, run on local processes or Ray, and read into a report.

Three layers, top to bottom (import-linter holds them): :mod:`.experiments` (the thesis' experiments: they
plan jobs and read their results into report sections), :mod:`.jobs` (the job kinds: what a job runs) and
:mod:`.engine` (jobs, cache, scheduler, specs, reports). Importing this package registers every built-in job
kind and experiment kind.

Public names:

- :class:`Job`, :func:`register_job_kind`, :class:`JobContext`, :class:`JobResult` — the stage interface;
- :func:`register_assistant_loader` — evaluate a learned assistant (a dependency named ``model``);
- :func:`register_experiment_kind`, :class:`ExperimentKind`, :class:`ExperimentContext` — new experiments;
- :func:`load_spec`, :func:`run_campaign`, :func:`campaign_status` — running one.
"""

from lad.evaluate.campaign import experiments as _experiments  # noqa: F401  (registers the experiment kinds)
from lad.evaluate.campaign import jobs as _jobs  # noqa: F401  (registers the job kinds)
from lad.evaluate.campaign.engine.executors import JobFailed, LocalExecutor, RayExecutor, make_executor, run_graph
from lad.evaluate.campaign.engine.experiment import (
    ExperimentContext,
    ExperimentKind,
    experiment_kinds,
    get_experiment_kind,
    register_experiment_kind,
)
from lad.evaluate.campaign.engine.job import (
    Job,
    JobContext,
    JobKind,
    JobResult,
    code_version,
    derive_seed,
    get_job_kind,
    job_kinds,
    register_job_kind,
    topological,
)
from lad.evaluate.campaign.engine.runner import (
    CampaignStatus,
    RunSummary,
    StageTime,
    campaign_status,
    run_campaign,
    stage_times,
)
from lad.evaluate.campaign.engine.spec import CampaignSpec, builtin_specs, load_spec, parse_spec
from lad.evaluate.campaign.engine.store import JobStore
from lad.evaluate.campaign.jobs.laps import register_assistant_loader

__all__ = [
    "CampaignSpec", "CampaignStatus", "ExperimentContext", "ExperimentKind", "Job", "JobContext", "JobFailed",
    "JobKind", "JobResult", "JobStore", "LocalExecutor", "RayExecutor", "RunSummary", "StageTime", "builtin_specs",
    "campaign_status", "code_version", "derive_seed", "experiment_kinds", "get_experiment_kind", "get_job_kind",
    "job_kinds", "load_spec", "make_executor", "parse_spec", "register_assistant_loader",
    "register_experiment_kind", "register_job_kind", "run_campaign", "run_graph", "stage_times", "topological",
]
