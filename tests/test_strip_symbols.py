"""tools/strip_symbols.py (run by `make` after each install): whatever it strips still loads, including the
patchelf-edited libraries that a plain GNU strip leaves unloadable."""

from __future__ import annotations

import importlib.util
import shutil
import subprocess
import sys
from pathlib import Path

import numpy
import pytest

pytestmark = pytest.mark.skipif(not (shutil.which("strip") and shutil.which("readelf")), reason="no GNU binutils")

SCRIPT = Path(__file__).parents[1] / "tools" / "strip_symbols.py"
spec = importlib.util.spec_from_file_location("strip_symbols", SCRIPT)
strip_symbols = importlib.util.module_from_spec(spec)
spec.loader.exec_module(strip_symbols)

LOAD_ALL = "import ctypes, sys; [ctypes.CDLL(path) for path in sys.argv[1:]]"


def _vendored_numpy_libraries() -> list[Path]:
    """numpy's wheel vendors OpenBLAS and libgfortran in numpy.libs, renamed and re-linked by patchelf."""
    folder = Path(numpy.__file__).parent.parent / "numpy.libs"
    found = sorted(folder.glob("*.so*")) if folder.is_dir() else []
    if not found:
        pytest.skip("this numpy has no vendored libraries (numpy.libs)")
    return found


def test_every_library_it_strips_still_loads(tmp_path):
    copies = []
    for library in _vendored_numpy_libraries():
        copy = tmp_path / library.name
        shutil.copy2(library, copy)
        strip_symbols.strip_file(copy, "strip")
        assert strip_symbols.segments_aligned(copy), copy
        copies.append(str(copy))
    # In a fresh process: numpy's own copies, loaded here, must not answer for them.
    subprocess.run([sys.executable, "-c", LOAD_ALL, *copies], check=True, capture_output=True)


def test_a_plain_strip_of_those_libraries_is_what_it_guards_against(tmp_path):
    """The check's reason: GNU strip re-lays out a patchelf-edited file so that ld.so refuses it."""
    broken = []
    for library in _vendored_numpy_libraries():
        copy = tmp_path / library.name
        subprocess.run(["strip", "--strip-unneeded", "-o", str(copy), str(library)], check=True)
        if not strip_symbols.segments_aligned(copy):
            broken.append(copy)
    if not broken:
        pytest.skip("this binutils strips numpy.libs soundly")
    loaded = subprocess.run([sys.executable, "-c", LOAD_ALL, *map(str, broken)], capture_output=True, text=True)
    assert loaded.returncode != 0 and "page-aligned" in loaded.stderr


def test_a_venv_without_gnu_strip_is_left_as_it_was(tmp_path, capsys):
    assert strip_symbols.main([str(tmp_path), "--strip", "no-such-strip"]) == 0
    assert "not GNU strip" in capsys.readouterr().out
