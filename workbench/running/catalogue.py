"""The study catalogue: every study by name, found through the entry-point group ``workbench.studies``.

The in-tree studies (package ``studies``) are this project's own entry points in
``pyproject.toml``; another package adds its studies the same way::

    [project.entry-points."workbench.studies"]
    my-study = "my_package.studies:STUDY"

The entry point's name is the study's name, and it names the study object (a
:class:`workbench.running.study.Study`, a paper study or suite, or any object with ``name`` and
``description`` that the command line knows how to run). A study is imported when it is loaded
(:func:`load_study`) or when every study is listed (:func:`study_names` lists without importing).
"""

from __future__ import annotations

import functools
import sys
from typing import Any

from workbench.errors import PluginError, one_line, unknown_name
from workbench.interface.registry import declared

ENTRY_POINT_GROUP = "workbench.studies"


@functools.lru_cache(maxsize=8)
def _scan(path: tuple[str, ...]) -> tuple[dict[str, Any], dict[str, str]]:
    return declared(ENTRY_POINT_GROUP, "study")


def _entry_points() -> dict[str, Any]:
    """The study entry points of the installed distributions, by name: read once per import path."""
    return _scan(tuple(sys.path))[0]


def study_names() -> list[str]:
    """The names of every study, sorted (no study is imported)."""
    return sorted(_entry_points())


def load_study(name: str) -> Any:
    """The study called ``name``: :class:`UnknownNameError` if none is, :class:`PluginError` if its
    entry point cannot be loaded or names an object that is not that study."""
    eps, clashes = _scan(tuple(sys.path))
    if name not in eps:
        raise unknown_name("study", name, list(eps))
    if name in clashes:
        raise PluginError(clashes[name])
    return _loaded(name, eps[name].value)


@functools.cache
def _loaded(name: str, value: str) -> Any:
    """The object the entry point ``name = value`` names (loaded once per process), held to it."""
    entry_point = _entry_points()[name]
    try:
        study = entry_point.load()
    except Exception as error:  # whatever a study module raises at import: its author's error, in one line
        raise PluginError(f"study {name!r} (entry point {value}) cannot be loaded: {one_line(error)}") from None
    if getattr(study, "name", None) != name or not isinstance(getattr(study, "description", None), str):
        raise PluginError(
            f"study {name!r} (entry point {value}) names {type(study).__name__} "
            f"{getattr(study, 'name', None)!r}, not a study called {name!r} with a description"
        )
    return study
