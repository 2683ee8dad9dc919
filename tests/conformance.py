"""The conformance checks every method must pass, in the manner of scikit-learn's
``check_estimator``: each property is one ``check_<property>(method_name, task_name)``.

A method that is known not to satisfy a task declares it in ``known_failures`` with the reason;
the suite then asserts that it does fail (so a declaration that has become false is caught).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from workbench import load_task, make, run
from workbench.metrics import BOUNDS_SLACK
from workbench.runner import Result


def solved(method_name: str, task_name: str, seed: int = 0) -> Result:
    """One run of a method with its default parameters, shared by the checks that only read it."""
    return _solved(method_name, task_name, seed)


@lru_cache(maxsize=None)
def _solved(method_name: str, task_name: str, seed: int) -> Result:
    return run(make(method_name), load_task(task_name), seed=seed)


def check_meets_constraints(method_name: str, task_name: str) -> None:
    """The solution is ``satisfied`` as the workbench measures it, or, for a declared known
    failure, it is not."""
    result = solved(method_name, task_name)
    reason = make(method_name).known_failures.get(task_name)
    row = result.row()
    if reason is None:
        assert row["status"] == "satisfied", (
            f"{method_name} on {task_name}: {row['status']}, max_error {row['max_error']:.3g}, {row['message']}"
        )
    else:
        assert row["status"] != "satisfied", (
            f"{method_name} on {task_name} is declared a known failure ({reason}) but satisfied it"
        )


def check_within_bounds(method_name: str, task_name: str) -> None:
    """Every returned posture lies within the plant's articulatory bounds."""
    task = load_task(task_name)
    result = solved(method_name, task_name)
    if result.solution is None or result.metrics.status == "failed":
        return  # a failed row has no postures; check_meets_constraints judges it
    for x in result.solution.x:
        assert np.all(x >= task.plant.lower - BOUNDS_SLACK), f"{method_name} leaves a lower bound"
        assert np.all(x <= task.plant.upper + BOUNDS_SLACK), f"{method_name} leaves an upper bound"


def check_deterministic(method_name: str, task_name: str) -> None:
    """The same seed gives the same trajectory and the same result columns (but time)."""
    first, second = solved(method_name, task_name), run(make(method_name), load_task(task_name), seed=0)
    a, b = first.row(), second.row()
    a.pop("wall_s"), b.pop("wall_s")
    assert a.keys() == b.keys()
    for key in a:
        same = a[key] == b[key] or (isinstance(a[key], float) and np.isnan(a[key]) and np.isnan(b[key]))
        assert same, f"{method_name} on {task_name}: {key} differs between runs ({a[key]} vs {b[key]})"
    if first.solution is not None:
        for xa, xb in zip(first.solution.x, second.solution.x):
            np.testing.assert_array_equal(xa, xb)


CHECKS = (check_meets_constraints, check_within_bounds, check_deterministic)
