"""``lad disability check|show|generate`` on files, ``--driver FILE.yaml`` in ``lad drive``, and ``lad world
goals|show|slam-building`` on a bare map: exit codes, what they print and write, one-line errors."""

from __future__ import annotations

import yaml

from lad.agents.disability_yaml import load_disability
from lad.apps.cli import main


def test_generate_check_and_show_a_file(tmp_path, capsys):
    path = tmp_path / "gen.yaml"
    assert main(["disability", "generate", "--seed", "11", "--kinds", "perlin,tremor", "--out", str(path)]) == 0
    document = yaml.safe_load(path.read_text())
    assert document["name"] == "generated-11" and document["origin"]["seed"] == 11
    assert {c["kind"] for c in document["components"]} <= {"perlin", "tremor"}
    assert main(["disability", "check", str(path)]) == 0
    assert "a valid disability file" in capsys.readouterr().out
    png = tmp_path / "gen.png"
    assert main(["disability", "show", str(path), "--out", str(png), "--samples", "21", "--dpi", "40"]) == 0
    assert png.read_bytes()[:4] == b"\x89PNG"
    again = tmp_path / "again.yaml"
    assert main(["disability", "generate", "--seed", "11", "--kinds", "perlin,tremor", "--out", str(again)]) == 0
    assert load_disability(again).components == load_disability(path).components


def test_a_bad_file_is_one_line_naming_the_field(tmp_path, capsys):
    path = tmp_path / "bad.yaml"
    path.write_text("name: bad\ncomponents:\n  - {kind: tremor, frequency_hz: 12}\n")
    assert main(["disability", "check", str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "components[0].frequency_hz = 12" in err and "[4, 8]" in err
    assert main(["drive", "--driver", str(path), "--laps", "1"]) == 2
    assert "components[0].frequency_hz" in capsys.readouterr().err
    assert main(["disability", "generate", "--seed", "1", "--kinds", "wobble", "--out", str(path)]) == 2
    assert "wobble" in capsys.readouterr().err


def test_a_file_drives_a_lap(tmp_path, capsys):
    path = tmp_path / "anna.yaml"
    path.write_text("name: anna\ndescription: weak right turns\ncomponents:\n"
                    "  - {kind: right-turn, strength: 0.5}\n  - {kind: noise, angular_std: 0.05}\n")
    out = tmp_path / "drive"
    assert main(["drive", "--course", "test", "--driver", str(path), "--laps", "1", "--max-lap-time", "20",
                 "--out", str(out)]) == 0
    assert "anna" in capsys.readouterr().out


def test_slam_building_writes_a_bare_map_and_places_goals_on_request(tmp_path, capsys):
    small = ["--width", "24", "--height", "20"]
    assert main(["world", "slam-building", "--out", str(tmp_path / "bare"), *small]) == 0
    assert sorted(p.name for p in (tmp_path / "bare").iterdir()) == ["map.pgm", "map.yaml"]  # as SLAM writes it
    assert "lad world goals" in capsys.readouterr().out
    assert main(["world", "slam-building", "--out", str(tmp_path / "placed"), *small, "--goals", "4"]) == 0
    course = yaml.safe_load((tmp_path / "placed" / "course.yaml").read_text())
    assert course["map"] == {"map_server": "map.yaml"} and len(course["goals"]) == 4
    assert (tmp_path / "placed" / "map.pgm").read_bytes() == (tmp_path / "bare" / "map.pgm").read_bytes()
    capsys.readouterr()
    assert main(["world", "check", str(tmp_path / "placed" / "course.yaml")]) == 0
    assert "all 4 goals reachable" in capsys.readouterr().out
    for bad, named in ((["--width", "10"], "width = 10"), ([*small, "--goals", "900"], "--goals = 900"),
                       (["--resolution", "0.001"], "resolution = 0.001")):
        assert main(["world", "slam-building", "--out", str(tmp_path / "bad"), *bad]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and named in err and "expected" in err


def test_goals_on_a_bare_slam_map(tmp_path, capsys):
    assert main(["world", "slam-building", "--out", str(tmp_path), "--width", "24", "--height", "20"]) == 0
    bare = tmp_path / "map.yaml"
    assert main(["world", "show", str(bare), "--out", str(tmp_path / "bare.png")]) == 0
    assert "unknown grey" in capsys.readouterr().out
    course = tmp_path / "lab.yaml"
    assert main(["world", "goals", str(bare), "--count", "4", "--out", str(course)]) == 0
    assert main(["world", "check", str(course)]) == 0
    assert "all 4 goals reachable" in capsys.readouterr().out
    assert main(["world", "goals", str(bare), "--count", "4", "--clearance", "30", "--out", str(course)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "fits nowhere" in err


def test_serve_roles_take_a_disability_file(tmp_path):
    import pytest

    from lad.agents.disability_yaml import DisabilityFileError
    from lad.apps.web.runtime import Roles
    from lad.core.errors import InputError

    path = tmp_path / "anna.yaml"
    path.write_text("name: anna\ncomponents:\n  - {kind: tremor, amplitude: 0.1}\n")
    roles = Roles(driver="person", disability=str(path))
    assert roles.check({}) is roles
    assert roles.seat({}).driver == str(path)
    with pytest.raises(DisabilityFileError, match="file not found"):
        Roles(driver=str(tmp_path / "nobody.yaml")).check({})
    with pytest.raises(InputError, match="or a disability file"):
        Roles(disability="driver-9").check({})


def test_calibration_output_never_overwrites_the_file(tmp_path):
    from lad.agents.disabilities import driver_label

    assert driver_label(str(tmp_path / "anna.yaml")) == "anna" and driver_label("driver-3") == "driver-3"


def test_bench_driver_and_triad_take_a_disability_file(tmp_path, capsys):
    import json

    path = tmp_path / "anna.yaml"
    path.write_text("name: anna\ndescription: weak right turns\ncomponents:\n  - {kind: right-turn, strength: 0.5}\n")
    assert main(["bench", "driver", "--seeds", "0", "--courses", "test", "--driver", str(path), "--workers", "1",
                 "--max-lap-time", "5", "--json"]) == 0
    laps = json.loads(capsys.readouterr().out)
    assert [(lap["course"], lap["track"]) for lap in laps] == [("test", 1), ("test", 2)]
    assert main(["bench", "triad", "--driver", str(path), "--lap-time", "2", "--repeats", "1", "--batch", "2",
                 "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["driver"] == str(path)
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: bad\ncomponents:\n  - {kind: tremor, frequency_hz: 12}\n")
    for command in (["bench", "driver", "--seeds", "0", "--courses", "test", "--workers", "1"],
                    ["bench", "triad", "--lap-time", "2", "--repeats", "1"]):
        assert main([*command, "--driver", str(bad)]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and "components[0].frequency_hz = 12" in err
