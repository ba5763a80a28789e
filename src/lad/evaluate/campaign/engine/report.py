"""Campaign reports: every experiment gives a :class:`Section` of tables and figures; :func:`write_report`
turns the sections into the run directory's ``results/`` (each table's data as parquet and CSV),
``figures/`` (PNG), ``report.md`` and a self-contained ``report.html`` (figures embedded as base64)."""

from __future__ import annotations

import base64
import html
import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import pyarrow as pa
import pyarrow.csv as pa_csv
import pyarrow.parquet as pq


@dataclass(frozen=True)
class Table:
    """A table of a report.

    Attributes:
        name: file stem of its data (``results/<name>.parquet``, ``.csv``).
        title: shown above it.
        columns: column headers.
        rows: display strings, one list per row.
        note: what every number is (n laps and seeds, the interval or std, the test behind a claim).
        records: the numbers behind it, one dict per row (what the parquet and CSV files hold).
    """

    name: str
    title: str
    columns: list[str]
    rows: list[list[str]]
    note: str = ""
    records: list[dict] = field(default_factory=list)
    shown: bool = True  # False: only its data files (e.g. one row per lap), not in the report's text


@dataclass(frozen=True)
class Figure:
    """A PNG already written under the run's ``figures/`` directory."""

    path: Path
    title: str
    caption: str = ""


@dataclass(frozen=True)
class Section:
    """One experiment's part of the report."""

    title: str
    text: list[str] = field(default_factory=list)
    tables: list[Table] = field(default_factory=list)
    figures: list[Figure] = field(default_factory=list)


def format_number(value, digits: int = 3) -> str:
    """``value`` with ``digits`` significant digits; ``—`` for a missing or non-finite value (never "nan")."""
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "—"
    if isinstance(value, int | bool):
        return str(value)
    return f"{value:.{digits}g}"


def format_percent(value) -> str:
    """``value`` as a percentage with one decimal, or ``—``."""
    if value is None or not math.isfinite(value):
        return "—"
    return f"{100 * value:.1f}%"


def _atomic_write_text(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    tmp.write_text(text, encoding="utf-8")
    tmp.replace(path)


def _write_table_data(table: Table, results: Path) -> list[Path]:
    if not table.records:
        return []
    data = pa.Table.from_pylist(table.records)
    parquet, csv = results / f"{table.name}.parquet", results / f"{table.name}.csv"
    for path, write in ((parquet, lambda p: pq.write_table(data, p)), (csv, lambda p: pa_csv.write_csv(data, p))):
        tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
        write(tmp)
        tmp.replace(path)
    return [parquet, csv]


def _markdown_table(table: Table) -> str:
    def cell(text: str) -> str:
        return str(text).replace("|", "\\|")

    lines = [f"**{table.title}**", "", "| " + " | ".join(cell(c) for c in table.columns) + " |",
             "|" + "|".join("---" for _ in table.columns) + "|"]
    lines += ["| " + " | ".join(cell(c) for c in row) + " |" for row in table.rows]
    if table.note:
        lines += ["", f"*{table.note}*"]
    return "\n".join(lines)


def render_markdown(title: str, preamble: list[str], sections: list[Section], root: Path) -> str:
    """The report as Markdown (figures linked relative to ``root``)."""
    out = [f"# {title}", "", *preamble, ""]
    for section in sections:
        out += [f"## {section.title}", ""]
        for paragraph in section.text:
            out += [paragraph, ""]
        for table in section.tables:
            if table.shown:
                out += [_markdown_table(table), ""]
        for figure in section.figures:
            out += [f"**{figure.title}**", "", f"![{figure.title}]({figure.path.relative_to(root).as_posix()})", ""]
            if figure.caption:
                out += [f"*{figure.caption}*", ""]
    return "\n".join(out)


def render_html(title: str, preamble: list[str], sections: list[Section]) -> str:
    """The report as one HTML page with every figure embedded (it can be mailed on its own)."""
    e = html.escape
    parts = [f"<!doctype html><html><head><meta charset='utf-8'><title>{e(title)}</title><style>"
             "body{font-family:sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222}"
             "table{border-collapse:collapse;margin:.5em 0}td,th{border:1px solid #bbb;padding:3px 8px;"
             "text-align:right}th{background:#eee}td:first-child,th:first-child{text-align:left}"
             ".note{color:#555;font-size:90%}img{max-width:100%}</style></head><body>", f"<h1>{e(title)}</h1>"]
    parts += [f"<p>{e(p)}</p>" for p in preamble]
    for section in sections:
        parts.append(f"<h2>{e(section.title)}</h2>")
        parts += [f"<p>{e(p)}</p>" for p in section.text]
        for table in (t for t in section.tables if t.shown):
            parts.append(f"<h3>{e(table.title)}</h3><table><tr>" + "".join(f"<th>{e(c)}</th>" for c in table.columns)
                         + "</tr>")
            parts += ["<tr>" + "".join(f"<td>{e(str(c))}</td>" for c in row) + "</tr>" for row in table.rows]
            parts.append("</table>" + (f"<p class='note'>{e(table.note)}</p>" if table.note else ""))
        for figure in section.figures:
            data = base64.b64encode(figure.path.read_bytes()).decode("ascii")
            parts.append(f"<h3>{e(figure.title)}</h3><img alt='{e(figure.title)}' src='data:image/png;base64,{data}'>")
            if figure.caption:
                parts.append(f"<p class='note'>{e(figure.caption)}</p>")
    parts.append("</body></html>")
    return "\n".join(parts)


def write_report(root: Path, title: str, preamble: list[str], sections: list[Section]) -> dict[str, Path]:
    """Write ``results/``, ``report.md`` and ``report.html`` under ``root`` (figures are written by the
    sections); returns the paths of the two reports."""
    results = root / "results"
    results.mkdir(parents=True, exist_ok=True)
    for section in sections:
        for table in section.tables:
            _write_table_data(table, results)
    md, page = root / "report.md", root / "report.html"
    _atomic_write_text(md, render_markdown(title, preamble, sections, root))
    _atomic_write_text(page, render_html(title, preamble, sections))
    return {"markdown": md, "html": page}
