"""The data commands end to end: record, bag info/repair, dataset build/info/show, drive --record, and
one-line errors."""

from __future__ import annotations

import json
import shutil

from lad.apps.cli import main


def test_record_then_build_info_and_show(tmp_path, capsys):
    out = tmp_path / "rec"
    assert main(["record", "--courses", "test", "--random-goals", "3", "--laps", "2", "--max-lap-time", "4",
                 "--out", str(out)]) == 0
    manifest = json.loads((out / "manifest.json").read_text())
    assert len(manifest["bags"]) == 2 and manifest["versions"]["rosbags"]
    assert manifest["bags"][0]["goals_name"] == "random-1" and len(manifest["bags"][0]["goals"]) == 3
    bag = out / manifest["bags"][0]["bag"]
    assert main(["bag", "info", str(bag)]) == 0
    assert "/scan" in capsys.readouterr().out
    ds = tmp_path / "ds"
    assert main(["dataset", "build", str(out), "--out", str(ds), "--train", "test", "--window", "5"]) == 0
    assert main(["dataset", "info", str(ds)]) == 0
    shown = capsys.readouterr().out
    assert "train" in shown and "observation.scan" in shown
    assert main(["dataset", "show", str(ds), "--episode", "1", "--out", str(tmp_path / "s.png")]) == 0
    assert (tmp_path / "s.png").stat().st_size > 10_000


def test_errors_are_one_line_with_exit_status_2(tmp_path, bags, capsys):
    assert main(["dataset", "build", str(tmp_path / "none"), "--out", str(tmp_path / "ds")]) == 2
    assert main(["dataset", "info", str(tmp_path)]) == 2
    assert main(["dataset", "build", str(bags[0]), "--out", str(tmp_path / "ds")]) == 2  # course test: no train
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 3 and all(line.startswith("error: ") for line in err)
    assert "training split" in err[2]
    assert not (tmp_path / "ds").exists()


def test_bag_repair_command(tmp_path, bags, capsys):
    bag = tmp_path / "lap"
    shutil.copytree(bags[0], bag)
    (bag / "metadata.yaml").unlink()
    mcap = next(bag.glob("*.mcap"))
    mcap.write_bytes(mcap.read_bytes()[:-5000])
    assert main(["bag", "info", str(bag)]) == 2
    assert "lad bag repair" in capsys.readouterr().err
    assert main(["bag", "repair", str(bag)]) == 0
    assert main(["bag", "info", str(bag)]) == 0
    assert "lad.complete: false" in capsys.readouterr().out


def test_drive_records_its_laps(tmp_path):
    bag = tmp_path / "bag"
    assert main(["drive", "--course", "test", "--laps", "2", "--max-lap-time", "3", "--out", str(tmp_path / "drive"),
                 "--record", str(bag)]) == 0
    assert sorted(p.name for p in bag.iterdir()) == ["lap-1", "lap-2"]
    assert (bag / "lap-1" / "metadata.yaml").exists()
    from lad.data.bag_reader import bag_info

    custom = bag_info(bag / "lap-2").custom
    assert custom["lad.complete"] == "true" and custom["lad.driver"] == "driver-3" and custom["lad.seed"] == "0"
    assert custom["lad.finish_time"] == "nan"  # cut off after 3 s
    # An existing bag is refused before anything is driven.
    assert main(["drive", "--course", "test", "--laps", "2", "--out", str(tmp_path / "again"),
                 "--record", str(bag)]) == 2
    assert not (tmp_path / "again").exists()


def test_dataset_build_names_the_folders_it_skips_for_want_of_metadata(tmp_path, bags, capsys):
    root = tmp_path / "rec"
    shutil.copytree(bags[0], root / "lap-1")
    shutil.copytree(bags[1], root / "lap-2")
    (root / "lap-2" / "metadata.yaml").unlink()  # a lap killed before it closed
    assert main(["dataset", "build", str(root), "--out", str(tmp_path / "ds"), "--train", "test",
                 "--window", "5"]) == 0
    err = capsys.readouterr().err
    assert "skipped 1 folder(s) with MCAP files but no metadata.yaml" in err and str(root / "lap-2") in err
