"""``lad bench driver``: the optimal driver's sweep over tracks and seeds, through typer's test runner."""

from __future__ import annotations

import json

from typer.testing import CliRunner

from lad.apps.bench_cli import app
from lad.core.errors import InputError


def test_the_command_prints_the_laps_and_records_the_table(tmp_path):
    runner = CliRunner()
    doc = tmp_path / "bench.md"
    result = runner.invoke(app, ["driver", "--courses", "test", "--seeds", "0:1", "--workers", "1",
                                 "--max-lap-time", "20", "--json", "--record", str(doc)])
    assert result.exit_code == 0, result.output
    laps = json.loads(result.stdout)
    assert [(lap["course"], lap["track"], lap["seed"], lap["lap_time"]) for lap in laps] == [
        ("test", 1, 0, None), ("test", 2, 0, None)]  # over time (20 s), not NaN: strict JSON
    text = doc.read_text()
    assert "lad bench driver --seeds 0:1 --courses test --max-lap-time 20" in text and "| all |" in text
    bad = runner.invoke(app, ["driver", "--seeds", "5:5"])  # `lad` prints an InputError as one line
    assert isinstance(bad.exception, InputError) and "holds no seed" in str(bad.exception)
