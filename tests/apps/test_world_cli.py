"""``lad world``: list, show, export, generate and check, driven through typer's test runner."""

from __future__ import annotations

import pytest
import yaml
from typer.testing import CliRunner

from lad.apps.world_cli import app
from lad.core.errors import CourseError, LadError, NotFoundError
from lad.world.catalogue import get_course
from lad.world.course import load_course, segment_set

runner = CliRunner()


def run(*args: str):
    return runner.invoke(app, list(args), catch_exceptions=True)


def test_list_shows_every_course_with_its_role_and_counts():
    result = run("list")
    assert result.exit_code == 0, result.output
    for name, role in (("train-corridor", "train"), ("validation", "validation"), ("test", "test")):
        assert name in result.output and role in result.output
    assert str(len(get_course("train-corridor").segments)) in result.output


def test_show_writes_a_png(tmp_path):
    out = tmp_path / "test.png"
    result = run("show", "test", "--out", str(out), "--dpi", "60")
    assert result.exit_code == 0, result.output
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 10_000
    assert "track 1:" in result.output and "track 2:" in result.output


def test_export_round_trip(tmp_path):
    result = run("export", "test", str(tmp_path / "maps"))
    assert result.exit_code == 0, result.output
    files = {p.name for p in (tmp_path / "maps").iterdir()}
    assert files == {"test.yaml", "test.pgm", "test.course.yaml"}
    original = get_course("test")
    again = load_course(tmp_path / "maps" / "test.course.yaml")
    assert again.grid.equals(original.grid)
    assert again.goals == original.goals and again.tracks == original.tracks
    assert segment_set(again.segments) == segment_set(original.segments)


def test_generate_writes_a_loadable_course(tmp_path):
    out = tmp_path / "flat.course.yaml"
    result = run("generate", "apartment", str(out), "--seed", "2", "--set", "width=14", "--description", "mine")
    assert result.exit_code == 0, result.output
    data = yaml.safe_load(out.read_text())
    assert data["map"] == {"generator": "apartment", "seed": 2, "width": 14}
    course = load_course(out)
    assert course.name == "flat" and course.grid.size_m == (14.0, 12.0) and len(course.tracks[1]) == len(course.goals)


def test_check_reports_reachability_for_a_wheelchair():
    result = run("check", "validation", "--wheelchair", "arty")
    assert result.exit_code == 0, result.output
    assert "reachable for arty" in result.output


def test_errors_reach_the_root_command_uncaught(tmp_path):
    assert isinstance(run("show", "atlantis").exception, NotFoundError)
    bad = run("generate", "maze", str(tmp_path / "x.yaml"))
    assert isinstance(bad.exception, CourseError) and "corridor_rooms" in str(bad.exception)
    assert isinstance(run("generate", "apartment", str(tmp_path / "x.yaml"), "--set", "width").exception, LadError)


@pytest.mark.parametrize("command", ["list", "show", "export", "generate", "check"])
def test_every_command_has_an_example(command):
    result = run(command, "--help")
    assert result.exit_code == 0 and "Example: lad world " + command in " ".join(result.output.split())
