"""Toy job kinds for the engine's tests: cheap, deterministic in their seed, and they leave a marker file per
run so that a test can count how often each job really ran."""

from __future__ import annotations

import os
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
