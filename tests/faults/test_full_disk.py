"""A full disk under every writer of data: ``lad drive --record``, ``lad record``, ``lad bag repair``,
``lad dataset build`` and ``lad campaign run``. Each says in one line which path could not be written and why,
exits with status 2, and leaves what it had written recoverable."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys

import pytest
from tests.faults.full_disk import needs_full_disk, on_full_disk

from lad.data.bag_reader import bag_info
from lad.data.bag_repair import repair_bag

pytestmark = needs_full_disk


def _one_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), err[-3000:]
    return lines[0]


def _lad(*args: str, **kwargs) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "lad.apps.cli", *args], capture_output=True, text=True,
                          timeout=600, **kwargs)


@pytest.fixture(scope="module")
def short_bag(tmp_path_factory):
    """A 12 s lap recorded on a disk with room."""
    root = tmp_path_factory.mktemp("short")
    done = _lad("drive", "--course", "test", "--laps", "1", "--max-lap-time", "12", "--out", str(root / "drive"),
                "--record", str(root / "lap"))
    assert done.returncode == 0, done.stderr
    return root / "lap"


def test_drive_record_onto_a_full_disk_is_one_line_and_the_bag_stays_repairable(tmp_path):
    status, err = on_full_disk(tmp_path, "1m", f'$LAD drive --course test --laps 1 --max-lap-time 120 --out '
                               f'{tmp_path}/drive --record "$DISK/bag"', keep="bag")
    line = _one_line(err)
    assert status == 2 and "disk/bag: recording stopped" in line and "No space left on device" in line
    assert "lad bag repair" in line
    kept = tmp_path / "kept"
    report = repair_bag(kept)
    assert report.dropped_bytes > 0
    assert bag_info(kept).topics["/scan"].count > 0 and bag_info(kept).custom["lad.complete"] == "false"


def test_repair_on_a_full_disk_leaves_the_bag_untouched_and_a_copy_repairs(tmp_path, short_bag):
    cut = tmp_path / "cut"
    shutil.copytree(short_bag, cut)
    (cut / "metadata.yaml").unlink()
    mcap = cut / "lap.mcap"
    mcap.write_bytes(mcap.read_bytes()[: mcap.stat().st_size * 9 // 10])
    before = {p.name: p.read_bytes() for p in cut.iterdir()}
    status, err = on_full_disk(tmp_path, "2m", f'cp -a {cut} "$DISK/lap" && (dd if=/dev/zero of="$DISK/filler" '
                               f'bs=4k 2>/dev/null; true) && $LAD bag repair "$DISK/lap"; s=$?; rm "$DISK/filler"; '
                               '(exit $s)', keep=".")
    line = _one_line(err)
    assert status == 2 and "No space left on device" in line and "the original bag is untouched" in line
    kept = tmp_path / "kept"
    assert sorted(p.name for p in kept.iterdir()) == ["lap"]  # no staging directory left
    assert {p.name: p.read_bytes() for p in (kept / "lap").iterdir()} == before
    assert repair_bag(kept / "lap").messages > 0


def test_record_onto_a_full_disk_is_one_line_and_a_rerun_keeps_every_finished_bag(tmp_path):
    args = "record --courses test --random-goals 3 --laps 2 --max-lap-time 20 --drivers driver-3,optimal"
    status, err = on_full_disk(tmp_path, "3m", f'$LAD {args} --out "$DISK/rec"', keep="rec")
    line = _one_line(err)
    assert status == 2 and "No space left on device" in line and "run the same command again" in line
    kept = tmp_path / "kept"
    manifest = json.loads((kept / "manifest.json").read_text())
    finished = {e["bag"]: {p.name: p.read_bytes() for p in (kept / e["bag"]).iterdir()} for e in manifest["bags"]}
    assert finished and not manifest["complete"]
    done = _lad(*args.split(), "--out", str(kept))
    assert done.returncode == 0, done.stderr
    manifest = json.loads((kept / "manifest.json").read_text())
    assert manifest["complete"] and len(manifest["bags"]) == 4
    for bag, files in finished.items():
        assert {p.name: p.read_bytes() for p in (kept / bag).iterdir()} == files


def test_dataset_build_onto_a_full_disk_is_one_line_and_leaves_nothing(tmp_path, short_bag):
    status, err = on_full_disk(tmp_path, "64k", f'$LAD dataset build {short_bag} --train test --window 5 '
                               '--out "$DISK/ds"', keep=".")
    line = _one_line(err)
    assert status == 2 and "disk/ds: cannot be written (No space left on device)" in line
    assert list((tmp_path / "kept").iterdir()) == []


@pytest.mark.parametrize("size", ["8k", "96k"])  # the event log fills it; the report does
def test_campaign_run_onto_a_full_disk_is_one_line(tmp_path, size):
    spec = tmp_path / "spec.yaml"
    spec.write_text("name: full\nseed: 1\nexperiments:\n  assistive:\n    kind: assistive\n    course: test\n"
                    "    goals: [12, 1]\n    drivers: [driver-1]\n    assistants: [none]\n    laps: 1\n"
                    "    max_lap_time: 20\n")
    status, err = on_full_disk(tmp_path, size, f'$LAD campaign run {spec} --workers 1 --out "$DISK/run"')
    line = _one_line(err)
    assert status == 2 and ("No space left on device" in line or "[Errno 28]" in line)
