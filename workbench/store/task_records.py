"""What a study folder's reports need of each task, written into the folder once (``tasks.json``)
so that ``workbench report`` and ``workbench plot`` never load a task file.

Per task: its ``reference_smoothness`` (the best-known smoothness, :mod:`workbench.reports.standings`),
its ``tolerance`` (the figures' dotted lines), and for the posture figures the plant's entry as the
task file gave it (a registered robot, or a table; a URDF path made absolute), whether postures
are drawn as links, the endpoints' dimension, and per sequence its name, its number of steps, the
2-D points its steps ask an endpoint to touch and, for an arm measured in space, the 3-D ones
(:func:`target_points`). A folder whose ``tasks.json`` is missing (written before there was
one), damaged, or of another format gets one line saying which, and to run its study into it
again as before: a resume, which keeps every row and writes the records anew
(:func:`read_task_records`, :func:`write_task_records`).
"""

from __future__ import annotations

import json
import tomllib
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from workbench.errors import WorkbenchError
from workbench.files import write_text

TASKS = "tasks.json"
"""The file, in a study folder, of what its reports need of each task."""

TASKS_FORMAT = 1
"""The schema version of :data:`TASKS`; another one is read as missing."""


def _task_path(name: str) -> Path:
    """The task file a study's task name stands for (as :func:`workbench.model.standard_tasks.load_task`)."""
    from workbench.model.standard_tasks import _robot_task_folder, _task_folder

    if name.endswith(".toml") or Path(name).exists():
        return Path(name)
    for folder in (_task_folder(), _robot_task_folder()):
        if (folder / f"{name}.toml").exists():
            return folder / f"{name}.toml"
    return Path(name)


def _plant_entry(name: str) -> Any:
    """The task file's ``plant`` entry, with a relative URDF path made absolute."""
    path = _task_path(name)
    with open(path, "rb") as handle:
        spec = tomllib.load(handle)["plant"]
    if isinstance(spec, dict) and "urdf" in spec:
        spec = {**spec, "urdf": str((path.parent / str(spec["urdf"])).resolve())}
    return spec


SPACE = ("x", "y", "z")
"""The components of a frame's origin that make an arm's drawing 3-D when it measures all three."""


def target_points(plant, sequence) -> np.ndarray | None:
    """The 3-D points ``(k, 3)`` (x, y, z of a frame's origin) that ``sequence``'s steps ask the
    endpoint frames of ``plant`` to reach, for drawings, when ``plant`` is a robot that measures
    all three (``robots.Robot``, its capability ``pinocchio``); each step's target per frame
    with two of its three given (a free one NaN: ``panda-pick-place``'s free heights). ``None``
    for any other plant (its drawings are 2-D: :meth:`workbench.model.task.Sequence.touch_points`)."""
    from workbench.model.plants import capabilities

    robot = capabilities(plant).pinocchio
    if robot is None or not set(SPACE) <= set(robot.components):
        return None
    width, origin = len(robot.components), [robot.components.index(axis) for axis in SPACE]
    points = []
    for step in sequence.steps:
        target = np.asarray(getattr(step, "target", ()), dtype=float)
        for start in range(0, len(target) - width + 1, width):
            point = target[[start + k for k in origin]]
            if np.isfinite(point).sum() >= 2:
                points.append(point)
    return np.array(points, dtype=float).reshape(-1, 3)


def task_record(name: str) -> dict:
    """What the reports need of the task named ``name`` (loaded from its task file)."""
    from workbench.model.plants import drawable
    from workbench.model.standard_tasks import load_task

    task = load_task(name)
    dims = len(task.plant.endpoints[0])
    return {
        "name": task.name,
        "reference_smoothness": task.reference_smoothness,
        "tolerance": float(task.tolerance),
        "plant": _plant_entry(name),
        "drawable": drawable(task.plant),
        "endpoint_dims": dims,
        "sequences": [_sequence_record(task.plant, s, dims) for s in task.sequences],
    }


def _sequence_record(plant, sequence, dims: int) -> dict:
    """A sequence's entry of :func:`task_record` (``points`` only for an arm measured in space,
    a free component ``null``)."""
    record = {"name": sequence.name, "steps": len(sequence), "buttons": sequence.touch_points(dims).tolist()}
    points = target_points(plant, sequence)
    if points is not None:
        record["points"] = [[v if np.isfinite(v) else None for v in point] for point in points.tolist()]
    return record


def write_task_records(
    folder: str | Path, names: list[str], fresh: bool = False, files: dict[str, str] | None = None
) -> Path:
    """Add to ``folder``'s :data:`TASKS` a record of each task of ``names`` it lacks (all anew if
    ``fresh``); a task already recorded keeps its first record, as its rows do. ``files`` gives, by
    task name, the task file of a task a run was given by file (its record is read from there)."""
    path = Path(folder) / TASKS
    records: dict[str, dict] = {}
    if not fresh and path.exists():
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
            if data.get("format") == TASKS_FORMAT:
                records = {name: record for name, record in data["tasks"].items() if _readable(record)}
        except (ValueError, KeyError, TypeError, AttributeError):
            records = {}  # damaged or of another format: written anew
    for name in names:
        if name not in records:
            records[name] = task_record((files or {}).get(name, name))
    return write_text(path, json.dumps({"format": TASKS_FORMAT, "tasks": records}, indent=1) + "\n")


def forget_task_records(folder: str | Path, names: set[str]) -> None:
    """Remove the records of tasks ``names`` from ``folder``'s :data:`TASKS`, so that the next
    :func:`write_task_records` writes them anew: a task whose rows are computed again from another
    content (:func:`workbench.store.inputs.check_resume`)."""
    path = Path(folder) / TASKS
    if not names or not path.exists():
        return
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
        records = {name: record for name, record in data["tasks"].items() if name not in names}
    except (ValueError, KeyError, TypeError, AttributeError):
        return  # unreadable: write_task_records writes it anew anyway
    write_text(path, json.dumps({**data, "tasks": records}, indent=1) + "\n")


@dataclass(frozen=True)
class SequenceRecord:
    """A sequence as the figures draw it: its name, steps, buttons ``(k, 2)`` and, for an arm
    measured in space, the 3-D points of its targets ``(k, 3)``, NaN where free (:func:`target_points`; ``None``
    otherwise, and in a record written before they were kept)."""

    name: str
    steps: int
    buttons: np.ndarray
    points: np.ndarray | None = None

    def __len__(self) -> int:
        return self.steps


@dataclass(frozen=True)
class TaskRecord:
    """A task as a folder's reports see it (one entry of :data:`TASKS`)."""

    name: str
    reference_smoothness: float | None
    tolerance: float
    plant_entry: Any
    drawable: bool
    endpoint_dims: int
    sequences: tuple[SequenceRecord, ...]

    @classmethod
    def of(cls, record: dict) -> TaskRecord:
        stated = record["reference_smoothness"]
        return cls(
            name=str(record["name"]),
            reference_smoothness=None if stated is None else float(stated),
            tolerance=float(record["tolerance"]),
            plant_entry=record["plant"],
            drawable=bool(record["drawable"]),
            endpoint_dims=int(record["endpoint_dims"]),
            sequences=tuple(
                SequenceRecord(
                    str(s["name"]),
                    int(s["steps"]),
                    np.array(s["buttons"], dtype=float).reshape(-1, 2),
                    None if "points" not in s else np.array(s["points"], dtype=float).reshape(-1, 3),
                )
                for s in record["sequences"]
            ),
        )

    @cached_property
    def plant(self):
        """The plant, built from its recorded entry (never a task file)."""
        from workbench.model.plants import load_plant

        return load_plant(self.plant_entry)

    @cached_property
    def link_points(self):
        """The plant's ``link_points`` (built from its recorded entry, never a task file)."""
        from workbench.model.plants import capabilities

        return capabilities(self.plant).link_points


def _readable(record: Any) -> bool:
    """Whether ``record`` reads as a :class:`TaskRecord` (one that does not is written anew)."""
    try:
        TaskRecord.of(record)
    except (ValueError, KeyError, TypeError, AttributeError):
        return False
    return True


def _rerun(folder: Path, tasks: str = "") -> str:
    """What mends ``folder``'s :data:`TASKS`: a resume (:func:`write_task_records` writes what it
    lacks or cannot read, and every row is kept), never ``--fresh``, which would discard the rows."""
    return (
        f"run its study into it again with the options it was run with{tasks}: a resume, which keeps "
        f"its rows and writes {TASKS} anew (workbench run STUDY ... --out {folder})"
    )


def read_task_records(folder: str | Path) -> dict[str, TaskRecord]:
    """``folder``'s :data:`TASKS`, by task name; a :class:`WorkbenchError` (one line) if it is
    missing (a folder written by an older workbench), cannot be read, is damaged, or is of
    another format, saying which and how to mend it (:func:`_rerun`)."""
    folder = Path(folder)
    path = folder / TASKS
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise WorkbenchError(
            f"{folder} has no {TASKS} (a folder written by an older workbench?): {_rerun(folder)}"
        ) from None
    except OSError as error:  # a rerun could not write it either
        raise WorkbenchError(f"{path} cannot be read: {error.strerror or error}") from None
    except UnicodeDecodeError:
        raise WorkbenchError(f"{folder} has a damaged {TASKS} (not UTF-8 text): {_rerun(folder)}") from None
    try:
        data = json.loads(text)
    except ValueError as error:
        raise WorkbenchError(f"{folder} has a damaged {TASKS} (not JSON: {error}): {_rerun(folder)}") from None
    found = data.get("format") if isinstance(data, dict) else None
    if isinstance(found, int) and not isinstance(found, bool) and found != TASKS_FORMAT:
        raise WorkbenchError(
            f"{folder} has a {TASKS} of format {found}, not {TASKS_FORMAT} (written by another version of "
            f"the workbench): {_rerun(folder)}"
        )
    try:
        if found != TASKS_FORMAT:
            raise ValueError
        return {name: TaskRecord.of(record) for name, record in data["tasks"].items()}
    except (ValueError, KeyError, TypeError, AttributeError):
        raise WorkbenchError(f"{folder} has a damaged {TASKS} (not a record of each task): {_rerun(folder)}") from None


def task_records_for(folder: str | Path, tasks) -> dict[str, TaskRecord]:
    """:func:`read_task_records`, checked to hold every task of ``tasks``."""
    folder = Path(folder)
    records = read_task_records(folder)
    missing = [t for t in dict.fromkeys(tasks) if t not in records]
    if missing:
        raise WorkbenchError(
            f"{folder} holds rows of task {missing[0]!r} but its {TASKS} no record of it (rows from an older "
            f"workbench?): {_rerun(folder, f', its tasks including {missing[0]!r}')}"
        )
    return records
