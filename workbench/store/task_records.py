"""What a study folder's reports need of each task, written into the folder once (``tasks.json``)
so that ``workbench report`` and ``workbench plot`` never load a task file.

Per task: its ``reference_smoothness`` (the best-known smoothness, :mod:`workbench.reports.standings`),
its ``tolerance`` (the figures' dotted lines), and for the posture figures the plant's entry as the
task file gave it (a registered robot, or a table; a URDF path made absolute), whether postures
are drawn as links, the endpoints' dimension, and per sequence its name, its number of steps, the
2-D points its steps ask an endpoint to touch and, for an arm measured in space, the 3-D ones
(:func:`target_points`). A folder written before there was a
``tasks.json`` gets one line saying to run its study again (:func:`read_task_records`).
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
                records = dict(data["tasks"])
        except (ValueError, KeyError, TypeError, AttributeError):
            records = {}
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


def read_task_records(folder: str | Path) -> dict[str, TaskRecord]:
    """``folder``'s :data:`TASKS`, by task name; a :class:`WorkbenchError` (one line) if it has
    none of this schema (a folder written by an older workbench)."""
    folder = Path(folder)
    path = folder / TASKS
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
        if data.get("format") != TASKS_FORMAT:
            raise ValueError
        return {name: TaskRecord.of(record) for name, record in data["tasks"].items()}
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        raise WorkbenchError(
            f"{folder} has no {TASKS} of format {TASKS_FORMAT} (written by an older workbench): run its "
            f"study into it again to report it (workbench run STUDY --fresh --out {folder})"
        ) from None


def task_records_for(folder: str | Path, tasks) -> dict[str, TaskRecord]:
    """:func:`read_task_records`, checked to hold every task of ``tasks``."""
    records = read_task_records(folder)
    missing = [t for t in dict.fromkeys(tasks) if t not in records]
    if missing:
        raise WorkbenchError(
            f"{Path(folder) / TASKS} has no record of task {missing[0]!r} (rows from an older workbench): "
            f"run its study into {folder} again with --fresh"
        )
    return records
