"""The ``lad`` command: one entry point, one sub-command group per topic.

Errors caused by bad input (:class:`lad.core.errors.LadError`) are printed in one line and exit with status 2;
so is a full disk (or quota) wherever a writer did not name its own file: the writers of bags, datasets and
campaign results say which file and keep what they finished. ``lad --debug ...`` shows the full traceback instead.
"""

from __future__ import annotations

import errno
import os
import sys

import typer

from lad.core.errors import LadError

app = typer.Typer(
    name="lad",
    help="Learning Assistance by Demonstration for smart wheelchairs.\n\nExample: lad world list",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


@app.callback()
def _root(debug: bool = typer.Option(False, "--debug", help="Show full tracebacks for errors.")) -> None:
    """Learning Assistance by Demonstration for smart wheelchairs."""


def _register_groups() -> None:
    # Sub-command groups live beside this file, one per topic; imported here so `lad --help` lists them.
    from lad.apps import (
        assistant_cli,
        bag_cli,
        bench_cli,
        campaign_cli,
        corrections_cli,
        dataset_cli,
        demo_cli,
        disability_cli,
        drive_cli,
        learn_cli,
        record_cli,
        reproduce_cli,
        ros_cli,
        serve_cli,
        study_cli,
        wheelchair_cli,
        world_cli,
    )

    app.add_typer(world_cli.app, name="world")
    app.add_typer(wheelchair_cli.app, name="wheelchair")
    app.add_typer(bench_cli.app, name="bench")
    app.add_typer(disability_cli.app, name="disability")
    app.command("demo")(demo_cli.demo)
    app.command("drive")(drive_cli.drive)
    app.add_typer(bag_cli.app, name="bag")
    app.add_typer(dataset_cli.app, name="dataset")
    app.command("record")(record_cli.record)
    app.add_typer(campaign_cli.app, name="campaign")
    app.add_typer(corrections_cli.app, name="corrections")
    app.command("reproduce")(reproduce_cli.reproduce)
    app.command("train")(learn_cli.train)
    app.command("tune")(learn_cli.tune)
    app.command("serve")(serve_cli.serve)
    app.add_typer(study_cli.app, name="study")
    app.add_typer(assistant_cli.app, name="assistant")
    app.add_typer(ros_cli.app, name="ros")


DISK_FULL = (errno.ENOSPC, errno.EDQUOT, errno.EFBIG)  # the file system is out of room, not a bug of lad


# Optional libraries by the extra of pyproject.toml that installs them: a command that needs one that is missing
# says which to install, in one line.
EXTRA_OF_MODULE = {"torch": "torch", "ray": "ray", "moviepy": "render", "pygame": "render", "irsim": "bench"}


def _is_usage_error(error: Exception) -> bool:
    """Whether ``error`` is click's own (a bad option or argument): click's ``ClickException``, or the copy of it
    that newer typer releases vendor as ``typer._click``, which does not derive from click's."""
    return any(cls.__name__ == "ClickException" and cls.__module__.endswith("click.exceptions")
               for cls in type(error).__mro__)


def main(argv: list[str] | None = None) -> int:
    """Run the CLI; returns the exit status (also used by the console script)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in argv
    _register_groups()
    try:
        app(args=argv, standalone_mode=False)
    except LadError as error:
        if debug:
            raise
        print(f"error: {error}", file=sys.stderr)
        return 2
    except OSError as error:
        if debug or error.errno not in DISK_FULL:
            raise
        where = f"{error.filename}: " if error.filename else ""
        print(f"error: {where}cannot write ({os.strerror(error.errno)}); free space on that disk and run the same "
              "command again", file=sys.stderr)
        return 2
    except ModuleNotFoundError as error:
        top = (error.name or "").split(".")[0]
        if debug or top not in EXTRA_OF_MODULE:
            raise
        extra = EXTRA_OF_MODULE[top]
        print(f"error: this needs {top}, an optional extra that is not installed: pip install -e '.[{extra}]' "
              f"(or pip install 'lad-toolkit[{extra}]')", file=sys.stderr)
        return 2
    except typer.Exit as done:
        return int(done.exit_code or 0)
    except (typer.Abort, KeyboardInterrupt):
        print("aborted", file=sys.stderr)
        return 130
    except Exception as error:  # click usage errors arrive here in standalone_mode=False
        if _is_usage_error(error):
            error.show()
            return error.exit_code
        raise
    return 0


if __name__ == "__main__":
    sys.exit(main())
