"""A command that needs an optional extra which is not installed says in one line what to install."""

from __future__ import annotations

import sys

import pytest
import typer

from lad.apps import cli


@pytest.mark.parametrize(("module", "extra"), [("torch", "torch"), ("ray", "ray"), ("moviepy.editor", "render")])
def test_a_missing_extra_is_a_one_line_error_naming_the_install(module, extra, monkeypatch, capsys):
    app = typer.Typer()

    @app.command()
    def needs() -> None:
        __import__(module)

    @app.command()
    def other() -> None:
        pass

    monkeypatch.setitem(sys.modules, module.split(".")[0], None)  # import raises ModuleNotFoundError
    monkeypatch.setattr(cli, "app", app)
    monkeypatch.setattr(cli, "_register_groups", lambda: None)
    assert cli.main(["needs"]) == 2
    err = capsys.readouterr().err.strip()
    assert f"pip install -e '.[{extra}]'" in err and "\n" not in err and err.startswith("error:")


def test_a_missing_module_of_no_extra_is_a_bug_with_a_traceback(monkeypatch):
    app = typer.Typer()

    @app.command()
    def needs() -> None:
        import lad_no_such_module  # noqa: F401

    @app.command()
    def other() -> None:
        pass

    monkeypatch.setattr(cli, "app", app)
    monkeypatch.setattr(cli, "_register_groups", lambda: None)
    with pytest.raises(ModuleNotFoundError):
        cli.main(["needs"])
