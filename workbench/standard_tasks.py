"""The standard tasks (docs/tasks.md, "Standard tasks"), shipped as task files and registered by name.

They are the same records a user writes (``workbench/tasks/*.toml``), so the task-file reader is
exercised by every standard task.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from workbench.errors import unknown_name
from workbench.task import Task
from workbench.taskfile import load_task_file


def _task_folder() -> Path:
    return Path(str(resources.files("workbench") / "tasks"))


def standard_task_names() -> list[str]:
    """Names of the standard tasks, sorted."""
    return sorted(p.stem for p in _task_folder().glob("*.toml"))


def load_task(name_or_path: str | Path) -> Task:
    """A standard task by name, or any task file by path (``.toml``)."""
    text = str(name_or_path)
    if text.endswith(".toml") or Path(text).exists():
        return load_task_file(text)
    if text not in standard_task_names():
        raise unknown_name("task", text, standard_task_names())
    return load_task_file(_task_folder() / f"{text}.toml")
