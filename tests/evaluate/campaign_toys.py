"""Toy job kinds for the engine's tests: cheap, deterministic in their seed, and they leave a marker file per
run so that a test can count how often each job really ran."""

from __future__ import annotations

import os
import time
import uuid
from pathlib import Path

import numpy as np

from lad.evaluate.campaign import JobContext, register_job_kind


def _mark(ctx: JobContext) -> None:
    markers = Path(ctx.params["markers"])
    markers.mkdir(parents=True, exist_ok=True)
    (markers / f"{ctx.params['name']}.{os.getpid()}.{uuid.uuid4().hex[:6]}").touch()


@register_job_kind("toy_draw", replace=True)
def toy_draw(ctx: JobContext) -> dict:
    """A number drawn from the job's seed, plus the sum of its inputs' numbers."""
    _mark(ctx)
    below = sum(result.value["x"] for result in ctx.inputs.values())
    (ctx.workdir / "note.txt").write_text(ctx.params["name"])
    return {"x": float(np.random.default_rng(ctx.seed).normal()) + below}


@register_job_kind("toy_fail", replace=True)
def toy_fail(ctx: JobContext) -> dict:
    """Always fails."""
    _mark(ctx)
    raise RuntimeError("toy failure")


@register_job_kind("toy_laps", units=lambda params: int(params["laps"]), replace=True)
def toy_laps(ctx: JobContext) -> dict:
    """Reports its first lap, then waits (at most ``wait`` seconds) for the file ``release`` before it reports
    the others; with ``fail``, raises instead. Returns whether the file came (rather than the time limit)."""
    laps = int(ctx.params["laps"])
    ctx.progress(1, laps)
    release = Path(ctx.params["release"])
    deadline = time.monotonic() + float(ctx.params.get("wait", 120.0))
    while not release.exists() and time.monotonic() < deadline:
        time.sleep(0.02)
    if ctx.params.get("fail"):
        raise RuntimeError("toy failure after a lap")
    for lap in range(2, laps + 1):
        ctx.progress(lap, laps)
    return {"released": release.exists()}


@register_job_kind("toy_drive", drives=True, replace=True)
def toy_drive(ctx: JobContext) -> dict:
    """A kind that says it drives laps (so the executor compiles the closed loop first); draws like toy_draw."""
    _mark(ctx)
    return {"x": float(np.random.default_rng(ctx.seed).normal())}


@register_job_kind("toy_threads", replace=True)
def toy_threads(ctx: JobContext) -> dict:
    """The thread count numba's parallel kernels would use in the worker running the job."""
    import numba

    return {"numba_threads": numba.get_num_threads()}


@register_job_kind("toy_blas", replace=True)
def toy_blas(ctx: JobContext) -> dict:
    """The thread counts of the BLAS libraries loaded in the worker running the job."""
    from threadpoolctl import threadpool_info

    return {"blas_threads": sorted({pool["num_threads"] for pool in threadpool_info() if pool["user_api"] == "blas"})}
