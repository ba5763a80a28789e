"""The project's results page (``docs/results.md``), generated from a finished run directory: its report's
tables (ours beside the thesis' published values, with n, intervals, power lines and censored laps) under a
header that says which profile and command produced them, when, on what machine and how long it took.

``lad campaign report RUN --results docs/results.md`` writes it (``lad reproduce --results`` at the end of a
run); the figures are copied beside it, into ``<page stem>-figures/``, so the page is self-contained in git.
"""

from __future__ import annotations

import dataclasses
import json
import shutil
import time
from pathlib import Path

from lad.evaluate.campaign.engine.report import Section, render_markdown
from lad.evaluate.campaign.engine.runner import PLAN, stage_times
from lad.evaluate.campaign.engine.spec import SPECS_DIR
from lad.evaluate.campaign.engine.store import JobStore

FULL = "reproduce-full"


def _wall_time(out: Path) -> tuple[float, int]:
    """[s] the sum over the command's runs (a resumed campaign has several) of each one's first job start to last
    job end, and the number of runs."""
    spans: dict[str, list[float]] = {}
    for e in JobStore(out).events():
        if e["event"] in ("started", "done"):
            spans.setdefault(e.get("attempt"), []).append(e["time"])
    return sum(max(t) - min(t) for t in spans.values()), len(spans)


def _spec_source(source: str) -> str:
    """A built-in spec by its place in the repository, any other by the path it was read from."""
    path = Path(source)
    built_in = path.parent.resolve() == SPECS_DIR.resolve() or (
        path.parts[-5:-1] == ("lad", "evaluate", "campaign", "specs") and (SPECS_DIR / path.name).is_file())
    if built_in:  # also a run made from another checkout of the repository
        return f"src/lad/evaluate/campaign/specs/{path.name}"
    return source


def _header(out: Path, page: Path) -> list[str]:
    plan = json.loads((out / PLAN).read_text(encoding="utf-8"))
    machine = plan.get("machine") or {}
    wall, runs = _wall_time(out)
    command = plan.get("command") or f"lad campaign run {out / 'spec.yaml'} --out {out}"
    stages = "; ".join(f"{s.kind} {s.jobs} job(s), {s.seconds:.0f} s of job time over {s.span:.0f} s"
                       for s in stage_times(out))
    profile = plan["name"]
    lines = []
    if profile != FULL:
        lines += [f"> **These numbers come from the `{profile}` campaign, not the full profile**: a smaller run "
                  "that shows the pipeline and the direction of the effects. The reproduction is "
                  "`lad reproduce --profile full`; regenerate this page from its run directory.", ""]
    lines += ["| | |", "|---|---|",
              f"| campaign | `{profile}` ({_spec_source(plan.get('source', ''))}) |",
              f"| command | `{command}` |",
              f"| run started | {plan.get('started', 'unknown')} |",
              f"| page written | {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())} |",
              f"| machine | {machine.get('cpu', 'unknown')}, {machine.get('cores', '?')} cores; "
              f"{machine.get('os', '')}; Python {machine.get('python', '')} |",
              f"| executor | {plan.get('executor', '?')}, {plan.get('workers', '?')} worker(s) |",
              f"| code version | `{plan['code_version']}` |",
              f"| jobs | {len(plan['jobs'])}; {wall / 60:.1f} min from the first job's start to the last one's end, "
              f"summed over {runs} run(s) of the command (imports and the report not included) |"]
    if stages:
        lines.append(f"| last run, per stage | {stages} |")
    lines += ["", "How to read the tables: every mean is over the n stated beside it (laps or training seeds), "
              "intervals are 95 % (Student t for a mean, bootstrap for a difference); 'improves' means a one-sided "
              "Welch t-test gives p < 0.05; each driver table's power line gives the smallest improvement its n and "
              "spread could detect at p < 0.05 with 80 % power. An unfinished lap is censored at the lap cap: its "
              "lap time counts as the cap (so a lap-time mean with unfinished laps is a lower bound) and the "
              "'finished k/n' columns count it. Columns marked (ref.) are the thesis' published values, not ours.",
              ""]
    return lines


def write_results(out: str | Path, page: str | Path, sections: list[Section]) -> Path:
    """Write the results page ``page`` for the finished run directory ``out`` from its report ``sections``
    (:func:`.runner.report_campaign`); copy the figures beside it. Returns the page's path."""
    out, page = Path(out), Path(page)
    page.parent.mkdir(parents=True, exist_ok=True)
    figures = page.parent / f"{page.stem}-figures"
    if figures.is_dir():
        shutil.rmtree(figures)
    figures.mkdir()
    moved = []
    for section in sections:
        copies = []
        for figure in section.figures:
            target = figures / figure.path.name
            shutil.copyfile(figure.path, target)
            copies.append(dataclasses.replace(figure, path=target))
        moved.append(dataclasses.replace(section, figures=copies))
    text = render_markdown("Results", ["<!-- Generated by `lad campaign report RUN --results`: do not edit by "
                                       "hand, regenerate it. -->", "", *_header(out, page)], moved, page.parent)
    tmp = page.with_name(f".{page.name}.tmp")
    tmp.write_text(text, encoding="utf-8")
    tmp.replace(page)
    return page
