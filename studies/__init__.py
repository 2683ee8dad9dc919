"""Studies, one module each: ``workbench run NAME`` runs the module's ``STUDY``.

A ``STUDY`` is a :class:`workbench.study.Study` (a grid of tasks x methods x seeds), a
:class:`workbench.reproduction.PaperStudy` (one of the paper's simulations, ``paper_*.py``) or a
:class:`workbench.reproduction.PaperSuite` (``paper``: all of them). Modules whose names start
with ``_`` hold shared code.
"""

from __future__ import annotations

import importlib
import pkgutil

from workbench.errors import unknown_name
from workbench.reproduction import PaperStudy, PaperSuite
from workbench.study import Study

AnyStudy = Study | PaperStudy | PaperSuite


def _modules() -> dict[str, AnyStudy]:
    found = {}
    for info in pkgutil.iter_modules(__path__):
        if info.name.startswith("_"):
            continue
        study = getattr(importlib.import_module(f"{__name__}.{info.name}"), "STUDY", None)
        if isinstance(study, (Study, PaperStudy, PaperSuite)):
            found[study.name] = study
    return found


def available() -> list[str]:
    """Names of the registered studies, sorted."""
    return sorted(_modules())


def load(name: str) -> AnyStudy:
    """The study called ``name``."""
    studies = _modules()
    if name not in studies:
        raise unknown_name("study", name, list(studies))
    return studies[name]
