"""`lad study`: stimuli listed, the simulated study written (CSV, summary, PNG), the threshold sweep."""

import csv

from lad.apps.cli import main


def test_simulate_and_sweep_write_their_files(tmp_path, capsys):
    cache, out = tmp_path / "cache", tmp_path / "out"
    common = ["--goals", "9,10,8,4", "--drives", "1", "--cache", str(cache)]
    assert main(["study", "stimuli", *common]) == 0
    listing = capsys.readouterr().out
    assert "g9-r1" in listing and "g4-r1" in listing
    assert main(["study", "simulate", *common, "--participants", "4", "--out", str(out)]) == 0
    rows = list(csv.DictReader((out / "trials.csv").open()))
    assert len(rows) == 4 * 4 * 5 and sum(r["analysed"] == "True" for r in rows) == 4 * 4 * 3
    summary = list(csv.DictReader((out / "summary.csv").open()))
    assert [r["combination"] for r in summary] == ["map", "haptic", "gaze", "both"]
    assert all(int(r["n"]) == 12 for r in summary)
    assert (out / "summary.png").stat().st_size > 1000 and "IIHS" in (out / "summary.md").read_text()
    assert main(["study", "sweep", *common, "--thresholds", "0.8,0.95", "--out", str(out / "sweep")]) == 0
    sweep = list(csv.DictReader((out / "sweep" / "sweep.csv").open()))
    assert len(sweep) == 2 * 4 and (out / "sweep" / "sweep.png").exists()


def test_bad_goal_is_one_line(tmp_path, capsys):
    assert main(["study", "stimuli", "--goals", "9,99", "--drives", "1", "--cache", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "99" in err
