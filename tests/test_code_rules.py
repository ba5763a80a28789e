"""Rules the code keeps that no linter checks.

- The package's modules use each other's public names only. Tests are white-box unit tests and may import the
  internals of the module they test; the package may not.
- No function takes more than 12 positional parameters, no numba kernel more than 20: beyond that, state goes
  in records (numba record arrays, NamedTuples) or keyword-only parameters (a command's options).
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


MAX_POSITIONAL = 12  # a function's positional parameters (``self`` and ``cls`` not counted)
MAX_POSITIONAL_KERNEL = 20  # a numba kernel's


def _is_kernel(function: ast.FunctionDef | ast.AsyncFunctionDef) -> bool:
    """Decorated by numba: ``@nb.njit(...)``, ``@numba.jit``, ``@njit``, ``@overload(...)`` and the like."""
    for decorator in function.decorator_list:
        target = decorator.func if isinstance(decorator, ast.Call) else decorator
        name = target.attr if isinstance(target, ast.Attribute) else getattr(target, "id", "")
        if name in ("njit", "jit", "generated_jit", "overload", "overload_method", "register_jitable", "vectorize",
                    "guvectorize", "cfunc"):
            return True
    return False


def long_signatures(folder: Path) -> list[str]:
    """``file:line: name takes N positional parameters (at most M)`` for every function over its limit."""
    found = []
    for path in sorted(folder.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if not isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                continue
            positional = [a.arg for a in (*node.args.posonlyargs, *node.args.args)]
            count = len(positional) - (positional[:1] in (["self"], ["cls"]))
            limit = MAX_POSITIONAL_KERNEL if _is_kernel(node) else MAX_POSITIONAL
            if count > limit:
                found.append(f"{path.relative_to(ROOT)}:{node.lineno}: {node.name} takes {count} positional "
                             f"parameters (at most {limit})")
    return found


def test_no_function_takes_too_many_positional_parameters():
    assert long_signatures(ROOT / "src") == []


def test_the_rule_counts_positional_parameters(tmp_path, monkeypatch):
    many = ", ".join(f"a{i}" for i in range(13))
    kernel = ", ".join(f"a{i}" for i in range(21))
    (tmp_path / "m.py").write_text(
        f"import numba as nb\n\ndef wide({many}):\n    pass\n\ndef options(*, {many}):\n    pass\n\n"
        f"class C:\n    def method(self, {', '.join(f'a{i}' for i in range(12))}):\n        pass\n\n"
        f"@nb.njit(cache=True)\ndef kernel({many}):\n    pass\n\n@nb.njit\ndef wider({kernel}):\n    pass\n")
    monkeypatch.setattr(sys.modules[__name__], "ROOT", tmp_path)
    assert long_signatures(tmp_path) == ["m.py:3: wide takes 13 positional parameters (at most 12)",
                                         "m.py:18: wider takes 21 positional parameters (at most 20)"]
