"""The root `lad` command: bad input is one line and exit status 2; --debug shows the traceback."""

import re
import subprocess
import sys

import pytest

from lad.apps.cli import main
from lad.core.errors import SpecError
from lad.sim.spec_yaml import get_spec, spec_to_yaml


def test_help_lists_every_group(capsys):
    assert main(["--help"]) == 0
    out = capsys.readouterr().out
    for group in ("world", "wheelchair", "bench", "demo"):
        assert group in out


def test_unknown_wheelchair_is_one_line_and_exit_2(capsys):
    assert main(["wheelchair", "urdf", "no-such-chair"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and err.startswith("error: ") and "arta" in err


def test_unknown_option_is_a_usage_message_without_a_traceback():
    done = subprocess.run([sys.executable, "-m", "lad.apps.cli", "drive", "--no-such-option"],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 2
    assert "No such option: --no-such-option" in done.stderr and "drive --help" in done.stderr
    assert "Traceback" not in done.stderr


def test_malformed_spec_file_names_file_and_field(tmp_path, capsys):
    bad = tmp_path / "chair.yaml"
    text = spec_to_yaml(get_spec("arta"))
    assert re.search(r"^max_linear_speed: 1\.0\b", text, re.M)
    bad.write_text(re.sub(r"^max_linear_speed: 1\.0", "max_linear_speed: -1.0", text, flags=re.M))
    assert main(["wheelchair", "urdf", str(bad)]) == 2
    err = capsys.readouterr().err
    assert str(bad) in err and "max_linear_speed" in err and "-1.0" in err


def test_debug_shows_the_traceback(tmp_path):
    with pytest.raises(SpecError):
        main(["--debug", "wheelchair", "urdf", str(tmp_path / "missing.yaml")])


def test_console_script_exit_status(tmp_path):
    done = subprocess.run([sys.executable, "-m", "lad.apps.cli", "wheelchair", "urdf", "nope"],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 2
    assert "Traceback" not in done.stderr


def test_table_headers_keep_their_units(capsys, monkeypatch):
    """Rich reads "[m]" as markup and drops it unless escaped: the units must reach the terminal."""
    monkeypatch.setenv("COLUMNS", "200")
    assert main(["wheelchair", "list"]) == 0
    out = capsys.readouterr().out
    assert "size L×W [m]" in out and "max turn [rad/s]" in out
    assert main(["world", "list"]) == 0
    assert "size [m]" in capsys.readouterr().out
