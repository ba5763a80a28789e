"""``lad disability``: the catalogue table, the distortion-map PNG, and one-line errors with exit status 2."""

from __future__ import annotations

import numpy as np
from PIL import Image

from lad.agents.disabilities import list_disabilities
from lad.apps.cli import main


def test_list_names_every_disability_with_its_description(capsys):
    assert main(["disability", "list"]) == 0
    out = capsys.readouterr().out
    for name in list_disabilities():
        assert name in out
    assert "overshoots" in out and "Tremor" in out


def test_show_writes_a_readable_png_of_the_map(tmp_path, capsys):
    out = tmp_path / "map.png"
    assert main(["disability", "show", "driver-2", "--out", str(out), "--samples", "51", "--dpi", "60"]) == 0
    printed = capsys.readouterr().out
    assert "driver-2" in printed and "PerlinDistortion(base=2" in printed
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    pixels = np.asarray(Image.open(out).convert("RGB"), dtype=np.int16)
    reddish = (pixels[..., 0] - pixels[..., 2]) > 60
    bluish = (pixels[..., 2] - pixels[..., 0]) > 60
    assert reddish.mean() > 0.02 and bluish.mean() > 0.02  # both directions of offset are drawn


def test_levels_change_the_map_that_is_described(capsys):
    assert main(["disability", "show", "driver-3", "--level", "right_turn=0"]) == 0
    assert "max +0.000" in capsys.readouterr().out


def test_unknown_names_and_bad_levels_are_one_line_with_exit_2(capsys):
    assert main(["disability", "show", "driver-42"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and err.startswith("error: ") and "driver-1" in err
    assert main(["disability", "show", "driver-1", "--level", "perlin=lots"]) == 2
    assert "perlin=lots" in capsys.readouterr().err
    assert main(["disability", "show", "driver-1", "--level", "tremor=1"]) == 2
    assert "tremor" in capsys.readouterr().err


def test_severity_and_calibrate_refuse_bad_input_in_one_line(capsys):
    for argv, words in ((["disability", "severity", "driver-42"], "driver-1"),
                        (["disability", "calibrate", "driver-42", "--ratio", "2"], "driver-1"),
                        (["disability", "calibrate", "driver-1", "--ratio", "1.0"], "--ratio"),
                        (["disability", "severity", "driver-1", "--courses", "test"], "test course")):
        assert main(argv) == 2, argv
        err = capsys.readouterr().err.strip()
        assert err.count("\n") == 0 and err.startswith("error: ") and words in err, (argv, err)
