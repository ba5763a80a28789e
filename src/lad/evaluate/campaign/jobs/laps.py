"""The ``evaluate`` job kind: laps of one driver with one assistant on one course, and the four assistive
metrics per lap (see :mod:`lad.evaluate.campaign.engine.job` for how to add a job kind).

An ``evaluate`` job's assistant is ``none``, ``simulated``, ``remote``, or the name of an *assistant loader*
(:func:`register_assistant_loader`) that builds an :class:`~lad.agents.assistant.Assistant` from a dependency's
result, e.g. a trained model: this is how learned assistants are evaluated once ``lad.learn`` registers one.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from lad.core.errors import ConfigError, NotFoundError
from lad.core.registry import Registry
from lad.evaluate.campaign.engine.job import JobContext, JobResult, finite_or_none, register_job_kind

BUILTIN_ASSISTANTS = ("none", "simulated", "remote")
AssistantLoader = Callable[[JobResult, Mapping[str, Any]], Any]
ASSISTANT_LOADERS: Registry[AssistantLoader] = Registry("assistant loader")


def register_assistant_loader(name: str, load: AssistantLoader) -> None:
    """Let ``evaluate`` jobs use ``assistant: name``: ``load(ctx.inputs["model"], params)`` returns the
    :class:`~lad.agents.assistant.Assistant` (e.g. a ``LearnedAssistant`` read from the model file of a ``train``
    job's directory). The job must then depend on that job under the name ``model``.

    Raises:
        ConfigError: ``name`` is a built-in assistant or is registered already.
    """
    if name in BUILTIN_ASSISTANTS or name in ASSISTANT_LOADERS:
        raise ConfigError("assistant loaders", "name", name, "a name that is neither built in nor registered")
    ASSISTANT_LOADERS.register(name, load)


def lap_cap(reference: JobResult, factor: float) -> float:
    """[s] a lap-time cap of ``factor`` × the longest lap of a finished ``evaluate`` job (the optimal driver's
    laps on the same course and goals): every lap of that reference counts, so the cap is at least ``factor``
    times each of them.

    Raises:
        ConfigError: ``factor`` is not positive, or a reference lap did not finish (its time is unknown).
    """
    if not factor > 0:
        raise ConfigError("evaluate", "lap_cap_factor", factor, "a positive multiple of the reference lap time")
    times = [lap["lap_time"] for lap in reference.value["laps"]]
    if not times or any(t is None for t in times):
        raise ConfigError("evaluate", "lap_cap", f"{sum(t is None for t in times)} of {len(times)} reference laps "
                          "unfinished", "a reference (the optimal driver) that finishes every lap: raise its "
                          "max_lap_time")
    return float(factor) * max(times)


@register_job_kind("evaluate", units=lambda params: int(params.get("laps", 1)),
                   summary="laps of a driver with an assistant; the assistive metrics per lap", drives=True)
def evaluate(ctx: JobContext) -> dict:
    """Laps of one driver with one assistant: ``course``, ``goals`` (goal ids) or ``track``, ``driver``,
    ``assistant``, ``help_policy``, ``laps`` (side by side), ``wheelchair``, ``max_lap_time`` [s],
    ``arbitration``, ``safety``. With ``lap_cap_factor`` and a dependency named ``lap_cap`` (an ``evaluate``
    job of the optimal driver on the same goals), the cap is that factor × its longest lap
    (:func:`lap_cap`) instead of ``max_lap_time``. The driver's disability is a dependency ``disability``'s (a
    ``generate_driver`` job) or a ``disability`` document in the parameters, when there is one
    (:func:`.drivers.job_disability`); else the catalogue's of that name. Returns the four assistive metrics
    per lap (``None`` where a lap did not finish), whether each lap finished, and the cap [s] it ran with."""
    from lad.agents.help_policy import HelpPolicy
    from lad.control.arbitration import ArbitrationConfig
    from lad.control.safety import SafetyConfig
    from lad.evaluate.campaign.jobs.drivers import job_disability
    from lad.evaluate.metrics import METRICS, lap_metrics
    from lad.sim.spec_yaml import get_spec
    from lad.triad.loop import Seat, Triad, TriadConfig
    from lad.world.catalogue import get_course

    p = ctx.params
    course = get_course(p["course"])
    spec = get_spec(p.get("wheelchair", "arta"))
    goals = tuple(p["goals"]) if p.get("goals") else course.tracks[int(p.get("track", 1))]
    assistant_name = p.get("assistant", "none")
    assistant: Any = assistant_name
    make_remote = None
    if assistant_name == "remote":
        from lad.agents.remote_assistant import remote_assistant_factory

        make_remote = remote_assistant_factory(course, spec)
    elif assistant_name not in BUILTIN_ASSISTANTS:
        if assistant_name not in ASSISTANT_LOADERS:
            raise NotFoundError(f"assistant {assistant_name!r}: neither built in ({', '.join(BUILTIN_ASSISTANTS)}) "
                                f"nor registered with register_assistant_loader")
        assistant = ASSISTANT_LOADERS.get(assistant_name)(ctx.inputs["model"], p)
    laps = int(p.get("laps", 1))
    cap = (lap_cap(ctx.inputs["lap_cap"], float(p["lap_cap_factor"])) if "lap_cap_factor" in p
           else float(p.get("max_lap_time", 600.0)))
    config = TriadConfig(arbitration=ArbitrationConfig(mode=p.get("arbitration", "ask_for_help")),
                         safety=SafetyConfig(mode=p.get("safety", "collision_avoidance")),
                         max_lap_time=cap, record_scans=False)
    seat = Seat(driver=p["driver"], assistant=assistant,
                help_policy=HelpPolicy(kind=p.get("help_policy", "always")))
    own = job_disability(ctx)  # a generated driver's or a disability file's; None: the catalogue's by name
    triad = Triad(course, spec, [seat] * laps, config, make_remote=make_remote,
                  disabilities=None if own is None else {p["driver"]: own})
    segments = len(goals) - 1
    trace = triad.run_lap(goals, seed=ctx.seed, progress=lambda done, total: ctx.progress(done // segments, laps))
    metrics = lap_metrics(trace)
    return {"laps": [{"lap": b + 1, "finished": bool(np.isfinite(metrics["lap_time"][b])),
                      **{name: finite_or_none(metrics[name][b]) for name in METRICS}} for b in range(laps)],
            "ticks": int(trace.time.shape[0]), "max_lap_time": cap}
