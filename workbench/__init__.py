"""The excess-degrees-of-freedom workbench: tasks, plants, the method interface and metrics.

The names below are the public API of a user and of a plugin author (docs/api.md); every other
module and name is importable but internal, and may change without notice::

    import workbench
    result = workbench.solve("cyclic-square", "pseudoinverse", seed=0)
    result.row()  # the result columns (docs/methods.md, "Result columns")

which is ``run(make("pseudoinverse"), load_task("cyclic-square"), seed=0)``.

``import workbench`` is light: each name is imported from its module on first use (PEP 562), so
numpy and the rest load only when a name is used, and torch, CasADi and Pinocchio only when a
method or plant that needs them runs.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from workbench.errors import MethodUnavailable, WorkbenchError
    from workbench.interface.method import KnownFailure, Method
    from workbench.interface.registry import available, make, register
    from workbench.interface.stepwise import StepwiseMethod
    from workbench.measure.history import HistoryRecord, recording
    from workbench.measure.metrics import Metrics, evaluate
    from workbench.measure.solution import Solution
    from workbench.model.constraints import ButtonConstraint, TargetConstraint
    from workbench.model.standard_tasks import load_task, robot_task_names, standard_task_names
    from workbench.model.task import ArticulatoryConstraint, Criterion, Sequence, Smoothness, Task
    from workbench.running.runner import Result, run, solve
    from workbench.store.columns import RESULT_COLUMNS, TIME_COLUMNS
    from workbench.testing import CheckResult, check_method, parametrize_with_checks

# Each public name and the module it lives in (docs/api.md lists them, one line each).
_HOMES: dict[str, str] = {
    # tasks
    "Task": "workbench.model.task",
    "Sequence": "workbench.model.task",
    "Smoothness": "workbench.model.task",
    "load_task": "workbench.model.standard_tasks",
    "standard_task_names": "workbench.model.standard_tasks",
    "robot_task_names": "workbench.model.standard_tasks",
    # the constraint kinds
    "TargetConstraint": "workbench.model.constraints",
    "ButtonConstraint": "workbench.model.constraints",
    "ArticulatoryConstraint": "workbench.model.task",
    "Criterion": "workbench.model.task",
    # methods: the contract and the registry
    "Method": "workbench.interface.method",
    "Solution": "workbench.measure.solution",
    "KnownFailure": "workbench.interface.method",
    "MethodUnavailable": "workbench.errors",
    "StepwiseMethod": "workbench.interface.stepwise",
    "HistoryRecord": "workbench.measure.history",
    "recording": "workbench.measure.history",
    "register": "workbench.interface.registry",
    "make": "workbench.interface.registry",
    "available": "workbench.interface.registry",
    # running and results
    "solve": "workbench.running.runner",
    "run": "workbench.running.runner",
    "Result": "workbench.running.runner",
    "RESULT_COLUMNS": "workbench.store.columns",
    "TIME_COLUMNS": "workbench.store.columns",
    "Metrics": "workbench.measure.metrics",
    "evaluate": "workbench.measure.metrics",
    "WorkbenchError": "workbench.errors",
    # conformance
    "check_method": "workbench.testing",
    "CheckResult": "workbench.testing",
    "parametrize_with_checks": "workbench.testing",
}

__all__ = [
    "RESULT_COLUMNS",
    "TIME_COLUMNS",
    "ArticulatoryConstraint",
    "ButtonConstraint",
    "CheckResult",
    "Criterion",
    "HistoryRecord",
    "KnownFailure",
    "Method",
    "MethodUnavailable",
    "Metrics",
    "Result",
    "Sequence",
    "Smoothness",
    "Solution",
    "StepwiseMethod",
    "TargetConstraint",
    "Task",
    "WorkbenchError",
    "available",
    "check_method",
    "evaluate",
    "load_task",
    "make",
    "parametrize_with_checks",
    "recording",
    "register",
    "robot_task_names",
    "run",
    "solve",
    "standard_task_names",
]


def __getattr__(name: str) -> Any:
    home = _HOMES.get(name)
    if home is None:
        raise AttributeError(f"module 'workbench' has no attribute {name!r}")
    value = getattr(importlib.import_module(home), name)
    globals()[name] = value  # the next look-up is a plain attribute
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
