"""Rules the code keeps that no linter checks.

- The package's modules use each other's public names only. Tests are white-box unit tests and may import the
  internals of the module they test; the package may not.
- No function takes more than 12 positional parameters, no numba kernel more than 20: beyond that, state goes
  in records (numba record arrays, NamedTuples) or keyword-only parameters (a command's options).
- The repository's words describe the code as it is: no work-log words (see ``LOG_WORDS``) in any tracked file,
  but in the names other projects chose (``FOREIGN_NAMES``).
"""

from __future__ import annotations

import ast
import re
import subprocess
import sys
from pathlib import Path

import pytest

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


# Spelled in pieces so that this file passes its own rule.
LOG_WORDS = ("ses" + "sion", "not rerun" + " since")
FOREIGN_NAMES = ("start_new_" + "ses" + "sion",  # subprocess.Popen
                 "ses" + "sionStorage",  # the browser's per-tab storage
                 "Inference" + "Ses" + "sion", "Ses" + "sionOptions",  # onnxruntime
                 "ses" + "sionId",  # the DevTools protocol's attached-target id
                 'scope="' + "ses" + 'sion"')  # pytest's fixture scope


def log_words(files: list[Path]) -> list[str]:
    """``file:line: word`` for every work-log word in ``files`` outside :data:`FOREIGN_NAMES`."""
    pattern = re.compile("|".join(re.escape(w) for w in LOG_WORDS), re.IGNORECASE)
    found = []
    for path in files:
        try:
            text = path.read_text(encoding="utf-8")
        except (UnicodeDecodeError, OSError):
            continue  # a binary file (a map, a picture)
        for number, line in enumerate(text.splitlines(), 1):
            for name in FOREIGN_NAMES:
                line = line.replace(name, "")
            found += [f"{path.relative_to(ROOT)}:{number}: {m.group(0)}" for m in pattern.finditer(line)]
    return found


def test_no_tracked_file_uses_a_work_log_word():
    listed = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True)
    if listed.returncode != 0:
        pytest.skip("not a git checkout: the tracked files are unknown")
    assert log_words([ROOT / name for name in listed.stdout.splitlines()]) == []


def test_the_word_rule_sees_a_word_and_spares_foreign_names(tmp_path, monkeypatch):
    (tmp_path / "a.md").write_text("one Ses" + "sion here\nstart_new_" + "ses" + "sion=True\n")
    monkeypatch.setattr(sys.modules[__name__], "ROOT", tmp_path)
    assert log_words([tmp_path / "a.md"]) == ["a.md:1: Ses" + "sion"]
