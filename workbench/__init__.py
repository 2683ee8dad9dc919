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
    from workbench.constraints import ButtonConstraint, TargetConstraint
    from workbench.errors import WorkbenchError
    from workbench.history import HistoryRecord, recording
    from workbench.method import KnownFailure, Method, Solution
    from workbench.metrics import Metrics, evaluate
    from workbench.registry import available, make, register
    from workbench.runner import RESULT_COLUMNS, TIME_COLUMNS, Result, run, solve
    from workbench.standard_tasks import load_task, robot_task_names, standard_task_names
    from workbench.stepwise import StepwiseMethod
    from workbench.task import ArticulatoryConstraint, Criterion, Sequence, Smoothness, Task
    from workbench.testing import CheckResult, check_method, parametrize_with_checks

# Each public name and the module it lives in (docs/api.md lists them, one line each).
_HOMES: dict[str, str] = {
    # tasks
    "Task": "workbench.task",
    "Sequence": "workbench.task",
    "Smoothness": "workbench.task",
    "load_task": "workbench.standard_tasks",
    "standard_task_names": "workbench.standard_tasks",
    "robot_task_names": "workbench.standard_tasks",
    # the constraint kinds
    "TargetConstraint": "workbench.constraints",
    "ButtonConstraint": "workbench.constraints",
    "ArticulatoryConstraint": "workbench.task",
    "Criterion": "workbench.task",
    # methods: the contract and the registry
    "Method": "workbench.method",
    "Solution": "workbench.method",
    "KnownFailure": "workbench.method",
    "StepwiseMethod": "workbench.stepwise",
    "HistoryRecord": "workbench.history",
    "recording": "workbench.history",
    "register": "workbench.registry",
    "make": "workbench.registry",
    "available": "workbench.registry",
    # running and results
    "solve": "workbench.runner",
    "run": "workbench.runner",
    "Result": "workbench.runner",
    "RESULT_COLUMNS": "workbench.runner",
    "TIME_COLUMNS": "workbench.runner",
    "Metrics": "workbench.metrics",
    "evaluate": "workbench.metrics",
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
