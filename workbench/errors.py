"""The workbench's error types.

Every error a user can cause (a malformed task, an unknown name, a bad parameter) is a
:class:`WorkbenchError` whose message is one sentence naming the field or name at fault, so that
the CLI can print it on one line and exit with status 2.
"""

from __future__ import annotations

import difflib


class WorkbenchError(ValueError):
    """Base class of every error the workbench raises for bad input."""


class TaskError(WorkbenchError):
    """A task, sequence or constraint is invalid; the message names the field."""


class TaskFileError(TaskError):
    """A task file cannot be read or does not follow the task-file format."""


class PlantError(WorkbenchError):
    """A plant specification is invalid or a plant lacks a backend a method needs."""


class UnknownNameError(WorkbenchError):
    """A method, task, plant or study name is not registered; the message lists the known ones."""


class ParameterError(WorkbenchError):
    """A method parameter is unknown or has a value of the wrong type or range."""


class PluginError(WorkbenchError):
    """A method's entry point cannot be loaded; the message names the entry point and its error."""


class MethodUnavailable(WorkbenchError):
    """Raised by a method's module at import when the method cannot run here (an optional library
    is missing); the registry then leaves the method out quietly. The message says what to install."""


def one_line(error: BaseException) -> str:
    """An exception as one line: its type and the first line of its message (for a plugin's error)."""
    lines = str(error).strip().splitlines()
    return f"{type(error).__name__}: {lines[0]}" if lines else type(error).__name__


def unknown_name(kind: str, name: str, known: list[str], near: list[str] | None = None) -> UnknownNameError:
    """Build the error for an unknown ``kind`` called ``name``: the closest of ``known`` (and of
    ``near``, names the caller lists itself), if one is close (:func:`did_you_mean`), then what is
    available."""
    listing = ", ".join(sorted(known)) or "none"
    hint = did_you_mean(name, [*known, *(near or [])])
    return UnknownNameError(f"unknown {kind} {name!r}{hint}; available: {listing}")


def did_you_mean(name: object, known: list[str]) -> str:
    """``" (did you mean 'X'?)"`` for the known name closest to a mistyped ``name``
    (:func:`difflib.get_close_matches` at its default cutoff, 0.6), or ``""`` if none is close."""
    close = difflib.get_close_matches(str(name), list(known), n=1)
    return f" (did you mean {close[0]!r}?)" if close else ""
