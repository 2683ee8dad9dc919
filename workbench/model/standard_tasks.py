"""The standard tasks (docs/tasks.md, "Standard tasks") and the robot tasks ("The robot tasks"),
shipped as task files and registered by name.

They are the same records a user writes, so the task-file reader is exercised by every one. The
standard tasks (``workbench/model/tasks/*.toml``) are the paper's, which the ``compare`` study and the
conformance checks run every method on; the robot tasks (``workbench/model/tasks/robots/*.toml``) are
the 3-D tasks of the real arms, run by ``compare-robots``, kept apart so that those stay as they are.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from workbench.errors import unknown_name
from workbench.model.task import Task
from workbench.model.taskfile import load_task_file


def _task_folder() -> Path:
    return Path(str(resources.files("workbench.model") / "tasks"))


def _robot_task_folder() -> Path:
    return _task_folder() / "robots"


def standard_task_names() -> list[str]:
    """Names of the standard tasks (the paper's), sorted."""
    return sorted(p.stem for p in _task_folder().glob("*.toml"))


def robot_task_names() -> list[str]:
    """Names of the robot tasks (the real arms in 3-D), sorted."""
    return sorted(p.stem for p in _robot_task_folder().glob("*.toml"))


def is_task_file(name_or_path: str | Path) -> bool:
    """Whether ``name_or_path`` names a task file rather than a registered task: it ends in
    ``.toml`` or is an existing path."""
    text = str(name_or_path)
    return text.endswith(".toml") or Path(text).exists()


def load_task(name_or_path: str | Path) -> Task:
    """A standard or robot task by name, or any task file by path (:func:`is_task_file`)."""
    text = str(name_or_path)
    if is_task_file(text):
        return load_task_file(text)
    for folder, names in ((_task_folder(), standard_task_names()), (_robot_task_folder(), robot_task_names())):
        if text in names:
            return load_task_file(folder / f"{text}.toml")
    raise unknown_name("task", text, standard_task_names() + robot_task_names())
