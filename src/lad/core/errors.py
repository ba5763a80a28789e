"""Typed errors for bad input, written for people.

Every error that bad input can cause derives from :class:`LadError`. The CLI prints such an error in one
line and exits with status 2; anything else is a bug and shows a traceback.
"""

from __future__ import annotations

from typing import Any


class LadError(Exception):
    """Base of every error caused by bad input (files, values, arguments)."""


class InputError(LadError, ValueError):
    """A value in a file or argument is malformed, missing or out of range.

    The message names where the value came from, which field it is, the value itself and what would be valid,
    e.g. ``course.yaml: goals[3].pose = [1, 2]: expected [x, y, yaw] in metres and radians``.

    Args:
        source: the file (or component) the value came from.
        field: the field's name or path inside the source.
        value: the offending value (quoted with ``repr``); omit for a missing field.
        expected: what a valid value looks like.
        problem: optional short description of what is wrong.
    """

    _MISSING = object()

    def __init__(self, source: Any, field: str, value: Any = _MISSING, expected: str = "", problem: str = ""):
        self.source = str(source)
        self.field = field
        self.value = value
        self.expected = expected
        self.problem = problem
        where = f"{self.source}: {field}" if field else self.source
        if value is InputError._MISSING:
            what = f"{where} is missing" if not problem else f"{where}: {problem}"
        else:
            shown = repr(value)
            if len(shown) > 80:
                shown = shown[:77] + "..."
            what = f"{where} = {shown}" + (f": {problem}" if problem else "")
        super().__init__(what + (f"; expected {expected}" if expected else ""))


class ConfigError(InputError):
    """A configuration dataclass was given an invalid value."""


class MapError(InputError):
    """A map (map_server YAML + image) is malformed or inconsistent."""


class CourseError(InputError):
    """A course file is malformed: bad goals, tracks, map or geometry."""


class UnreachableGoalError(CourseError):
    """A goal cannot be reached by the wheelchair's footprint from the course's other goals."""


class SpecError(InputError):
    """A wheelchair specification is malformed or physically implausible."""


class NotFoundError(LadError, KeyError):
    """A name (course, wheelchair, disability, ...) is not in its registry."""

    def __str__(self) -> str:  # KeyError quotes its argument; people want the sentence.
        return str(self.args[0]) if self.args else ""


def require(condition: bool, error_type: type[InputError], source: Any, field: str, value: Any,
            expected: str, problem: str = "") -> None:
    """Raise ``error_type(source, field, value, expected, problem)`` unless ``condition`` holds."""
    if not condition:
        raise error_type(source, field, value, expected, problem)


class BagError(InputError):
    """A bag is missing, unreadable, truncated, or lacks the topics a dataset needs."""

    def __init__(self, path: Any, problem: str, fix: str = ""):
        super().__init__(path, "", problem=problem)
        self.fix = fix
        self.args = (f"{path}: {problem}" + (f"; {fix}" if fix else ""),)


class DatasetError(InputError):
    """A dataset directory is malformed, or a dataset cannot be built from what it was given."""

    def __init__(self, path: Any, problem: str, fix: str = ""):
        super().__init__(path, "", problem=problem)
        self.fix = fix
        self.args = (f"{path}: {problem}" + (f"; {fix}" if fix else ""),)
