"""What a study folder's reports need of each method label, written into the folder
(``methods.json``) so that ``workbench report`` never asks the registry.

Per label: the registered method name(s) its rows come from, and ``control``: what the method
declares itself a control for (:attr:`workbench.interface.method.Method.control`; ``""`` for a
method compared on its merits). The summary leaves controls out of the common tasks and says
so. The study runner writes it (the store sits below the method interface, so the runner, which
knows the methods, hands the records in). Unlike ``tasks.json``, each run records its labels
anew: a control declaration is how the reports read a method's rows, not something the rows were
computed from, so the latest declaration is the one to show; labels the run did not touch keep
their records. A folder written before there was a ``methods.json`` (or of another format)
reads as ``None``: the summary then says it records no controls.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

from workbench.files import write_text

METHODS = "methods.json"
"""The file, in a study folder, of what its reports need of each method label."""

METHODS_FORMAT = 1
"""The schema version of :data:`METHODS`; another one is read as missing."""


@dataclass(frozen=True)
class MethodRecord:
    """A method label as a folder's reports see it (one entry of :data:`METHODS`).

    Attributes:
        methods: The registered method names of the label's specs, in order (one, mostly).
        control: What the method is a control for, in a sentence; ``""``: not a control.
    """

    methods: tuple[str, ...]
    control: str = ""

    def as_dict(self) -> dict:
        return {"methods": list(self.methods), "control": self.control}

    @classmethod
    def of(cls, record: dict) -> MethodRecord:
        return cls(methods=tuple(str(name) for name in record["methods"]), control=str(record["control"]))


def read_method_records(folder: str | Path) -> dict[str, MethodRecord] | None:
    """``folder``'s :data:`METHODS`, by label; ``None`` if it has none of this format (a folder
    written by an older workbench)."""
    try:
        data = json.loads((Path(folder) / METHODS).read_text(encoding="utf-8"))
        if data.get("format") != METHODS_FORMAT:
            return None
        return {str(label): MethodRecord.of(record) for label, record in data["methods"].items()}
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return None


def write_method_records(folder: str | Path, records: Mapping[str, MethodRecord], fresh: bool = False) -> Path:
    """Write ``records`` (by label) into ``folder``'s :data:`METHODS`, keeping the records of
    other labels already there (none if ``fresh``); labels in sorted order, so that the same
    records give the same bytes."""
    kept = {} if fresh else (read_method_records(folder) or {})
    merged = {**kept, **records}
    data = {"format": METHODS_FORMAT, "methods": {label: merged[label].as_dict() for label in sorted(merged)}}
    return write_text(Path(folder) / METHODS, json.dumps(data, indent=1) + "\n")


def controls(records: Mapping[str, MethodRecord] | None) -> dict[str, str]:
    """The labels of ``records`` that are controls, with what each controls for (empty for
    ``None``, a folder with no records)."""
    return {label: record.control for label, record in (records or {}).items() if record.control}
