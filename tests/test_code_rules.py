"""Rules the code keeps that no linter checks: the package's modules use each other's public names only.

Tests are white-box unit tests and may import the internals of the module they test; the package may not.
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def private_imports(folder: Path) -> list[str]:
    """``file:line: module.name`` for every ``from lad... import _name`` under ``folder``."""
    found = []
    for path in sorted(folder.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.ImportFrom) and (node.module or "").split(".")[0] == "lad":
                found += [f"{path.relative_to(ROOT)}:{node.lineno}: {node.module}.{alias.name}"
                          for alias in node.names if alias.name.startswith("_") and not alias.name.startswith("__")]
    return found


def test_no_module_of_the_package_imports_another_modules_private_name():
    assert private_imports(ROOT / "src") == []


def test_the_rule_sees_a_private_import(tmp_path, monkeypatch):
    (tmp_path / "m.py").write_text("from lad.world.grid import _hidden, public\nfrom lad.world import grid\n"
                                   "from numpy import _private_of_another_package\n")
    monkeypatch.setattr(sys.modules[__name__], "ROOT", tmp_path)
    assert private_imports(tmp_path) == ["m.py:1: lad.world.grid._hidden"]
