"""The excess-degrees-of-freedom workbench: tasks, plants, the method interface and metrics.

Public entry points::

    from workbench import load_task, make, run
    result = run(make("pseudoinverse"), load_task("cyclic-square"), seed=0)
    result.row()  # the result columns (docs/methods.md, "Result columns")
"""

from workbench.errors import WorkbenchError
from workbench.history import HistoryRecord, recording
from workbench.method import KnownFailure, Method, Solution
from workbench.metrics import evaluate
from workbench.registry import available, make, register
from workbench.runner import RESULT_COLUMNS, Result, run
from workbench.standard_tasks import load_task, robot_task_names, standard_task_names
from workbench.task import Sequence, Smoothness, Task

__all__ = [
    "RESULT_COLUMNS",
    "HistoryRecord",
    "KnownFailure",
    "Method",
    "Result",
    "Sequence",
    "Smoothness",
    "Solution",
    "Task",
    "WorkbenchError",
    "available",
    "evaluate",
    "load_task",
    "make",
    "recording",
    "register",
    "robot_task_names",
    "run",
    "standard_task_names",
]
