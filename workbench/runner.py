"""Running one method on one task: timing, exceptions, metrics, the result row.

:func:`run` is the single place where a method's :meth:`~workbench.method.Method.solve` is called
for a result: it times the call, turns an exception into a ``failed`` result carrying the message,
and has the workbench compute the metrics. Studies call it once per grid cell.
"""

from __future__ import annotations

import hashlib
import json
import time
import traceback
from dataclasses import asdict, dataclass
from typing import Any

from workbench.method import Method, Solution
from workbench.metrics import Metrics, evaluate, failed_metrics
from workbench.task import Task

#: Result columns in their fixed order (DESIGN.md, "Result rows").
RESULT_COLUMNS: tuple[str, ...] = (
    "study", "task", "method", "label", "param_hash", "seed",
    "status", "satisfied", "max_error", "rms_error", "smoothness", "smoothness_joint",
    "objective", "iterations", "iterations_to_tol", "wall_s", "message", "params",
)


def param_hash(params: dict[str, Any]) -> str:
    """A short stable hash of a method's parameters (the key of a parameter set)."""
    text = json.dumps(params, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:12]


@dataclass
class Result:
    """One (task, method, parameter set, seed) run: identifiers, metrics, time, solution."""

    task: str
    method: str
    params: dict[str, Any]
    seed: int
    metrics: Metrics
    wall_s: float
    solution: Solution | None
    study: str = ""
    label: str = ""

    def row(self) -> dict[str, Any]:
        """The result row, with the columns of :data:`RESULT_COLUMNS` in order."""
        values = asdict(self.metrics)
        values.update(
            study=self.study, task=self.task, method=self.method, label=self.label or self.method,
            seed=self.seed,
            param_hash=param_hash(self.params), wall_s=self.wall_s,
            params=json.dumps(self.params, sort_keys=True, default=str),
        )
        return {column: values[column] for column in RESULT_COLUMNS}


def run(method: Method, task: Task, seed: int, study: str = "", label: str = "") -> Result:
    """Solve ``task`` with ``method`` and ``seed``; never raises for a method's own failure.

    ``study`` and ``label`` (the method's name in tables, e.g. with its parameter set) only mark
    the result row."""
    start = time.perf_counter()
    try:
        solution = method.solve(task, seed)
    except Exception as error:  # a failing method becomes a failed row, never a crash
        wall = time.perf_counter() - start
        last = traceback.extract_tb(error.__traceback__)[-1]
        where = f" at {last.filename.rsplit('/', 1)[-1]}:{last.lineno}"
        metrics = failed_metrics(f"{type(error).__name__}: {error}{where}")
        return Result(task.name, method.name, method.param_dict(), seed, metrics, wall, None, study, label)
    wall = time.perf_counter() - start
    return Result(task.name, method.name, method.param_dict(), seed, evaluate(task, solution), wall,
                  solution, study, label)


def run_many(method: Method, task: Task, seeds: list[int], study: str = "", label: str = "") -> list[Result]:
    """:func:`run` for several seeds at once, through the method's ``solve_many(task, seeds)``
    (one batched computation giving each seed the numbers of its own ``solve``). The rows share
    the batch's time equally; an exception fails every row of the batch."""
    start = time.perf_counter()
    try:
        solutions = method.solve_many(task, list(seeds))
    except Exception as error:  # a failing method becomes failed rows, never a crash
        wall = (time.perf_counter() - start) / len(seeds)
        metrics = failed_metrics(f"{type(error).__name__}: {error}")
        return [Result(task.name, method.name, method.param_dict(), seed, metrics, wall, None, study, label)
                for seed in seeds]
    wall = (time.perf_counter() - start) / len(seeds)
    return [Result(task.name, method.name, method.param_dict(), seed, evaluate(task, solution), wall, solution,
                   study, label) for seed, solution in zip(seeds, solutions)]
