"""Studies: declarative grids of tasks x methods x seeds, one module each.

Each module here defines ``STUDY = workbench.study.Study(...)``; ``workbench run NAME`` runs it.
"""

from __future__ import annotations

import importlib
import pkgutil

from workbench.errors import unknown_name
from workbench.study import Study


def _modules() -> dict[str, Study]:
    found = {}
    for info in pkgutil.iter_modules(__path__):
        study = getattr(importlib.import_module(f"{__name__}.{info.name}"), "STUDY", None)
        if isinstance(study, Study):
            found[study.name] = study
    return found


def available() -> list[str]:
    """Names of the registered studies, sorted."""
    return sorted(_modules())


def load(name: str) -> Study:
    """The study called ``name``."""
    studies = _modules()
    if name not in studies:
        raise unknown_name("study", name, list(studies))
    return studies[name]
