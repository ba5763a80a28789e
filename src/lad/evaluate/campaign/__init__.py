"""Evaluation campaigns: experiments expand into a graph of jobs (collect → build dataset → train → evaluate),
each cached on disk by a hash of its inputs, run on local processes or Ray, and read into a report.

Public names:

- :class:`Job`, :func:`register_job_kind`, :class:`JobContext`, :class:`JobResult` — the stage interface;
- :func:`register_assistant_loader` — evaluate a learned assistant (a dependency named ``model``);
- :func:`register_experiment_kind`, :class:`ExperimentKind`, :class:`ExperimentContext` — new experiments;
- :func:`load_spec`, :func:`run_campaign`, :func:`campaign_status` — running one.
"""

from lad.evaluate.campaign import correcting as _correcting  # noqa: F401  (oversee, select_closed_loop)
from lad.evaluate.campaign import stages as _stages  # noqa: F401  (registers collect, build_dataset, evaluate)
from lad.evaluate.campaign import training as _training  # noqa: F401  (train, select_model; the learned assistant)
from lad.evaluate.campaign.executors import JobFailed, LocalExecutor, RayExecutor, make_executor, run_graph
from lad.evaluate.campaign.experiments import (
    ExperimentContext,
    ExperimentKind,
    experiment_kinds,
    get_experiment_kind,
    register_experiment_kind,
)
from lad.evaluate.campaign.jobs import (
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
from lad.evaluate.campaign.runner import (
    CampaignStatus,
    RunSummary,
    StageTime,
    campaign_status,
    run_campaign,
    stage_times,
)
from lad.evaluate.campaign.spec import CampaignSpec, builtin_specs, load_spec, parse_spec
from lad.evaluate.campaign.stages import register_assistant_loader
from lad.evaluate.campaign.store import JobStore

__all__ = [
    "CampaignSpec", "CampaignStatus", "ExperimentContext", "ExperimentKind", "Job", "JobContext", "JobFailed",
    "JobKind", "JobResult", "JobStore", "LocalExecutor", "RayExecutor", "RunSummary", "StageTime", "builtin_specs",
    "campaign_status", "code_version", "derive_seed", "experiment_kinds", "get_experiment_kind", "get_job_kind",
    "job_kinds", "load_spec", "make_executor", "parse_spec", "register_assistant_loader",
    "register_experiment_kind", "register_job_kind", "run_campaign", "run_graph", "stage_times", "topological",
]
