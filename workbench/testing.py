"""The conformance checks every method must pass, shipped with the package.

In the manner of scikit-learn's ``check_estimator``: each property is one
``check_<property>(method_name, task_name)`` that raises ``AssertionError`` with the evidence.
A plugin author checks their own method without a clone of this repository, from the command
line (``workbench --load my_method.py check my-method``) or from their own tests::

    from workbench.testing import parametrize_with_checks

    @parametrize_with_checks(["my-method"])
    def test_conformance(check, method, task):
        check(method, task)

A method that is known not to satisfy a task declares a
:class:`~workbench.interface.method.KnownFailure` (status and range of ``max_error``); the checks, which run
the method with its defaults, then hold it both ways to the declaration that applies to them: a
known failure that starts passing fails the check (the declaration is stale), and so does one that
gets worse (another status, or an error outside the declared range). A declaration for another
parameter set (its ``when``) is not checked here.

The constraint functions of a task have their own check, :func:`check_function` (from
:mod:`workbench.model.functions`, where a :class:`~workbench.model.task.Task` calls it on every function of
the user's): value, Jacobian against finite differences, batched helpers and CasADi form held to
each other.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass
from functools import cache
from typing import Any

import numpy as np

from workbench.errors import WorkbenchError
from workbench.interface.method import Method, known_failure
from workbench.interface.registry import get, make
from workbench.measure.metrics import BOUNDS_SLACK
from workbench.measure.solution import Solution
from workbench.model.functions import check_function as check_function  # re-exported: the functions' check
from workbench.model.standard_tasks import load_task, standard_task_names
from workbench.model.task import Task
from workbench.running.runner import Result, run, run_many
from workbench.store.columns import TIME_COLUMNS

Check = Callable[[str, str], None]


def solved(method_name: str, task_name: str, seed: int = 0) -> Result:
    """One run of a method with its default parameters, shared by the checks that only read it."""
    return _solved(method_name, task_name, seed)[1]


@cache
def _solved(method_name: str, task_name: str, seed: int) -> tuple[Method, Result]:
    """:func:`solved`, with the instance that ran it."""
    method = make(method_name)
    return method, run(method, load_task(task_name), seed=seed)


def _same_rows(first: Result, second: Result, what: str) -> None:
    """Assert that two runs give the same result columns (but time), the same trajectory and the
    same history (but its seconds)."""
    a, b = first.row(), second.row()
    for key in TIME_COLUMNS:
        a.pop(key), b.pop(key)
    for key in a:
        same = a[key] == b[key] or (isinstance(a[key], float) and np.isnan(a[key]) and np.isnan(b[key]))
        assert same, f"{first.method} on {first.task}: {key} differs {what} ({a[key]} vs {b[key]})"
    if first.solution is not None and second.solution is not None:
        for xa, xb in zip(first.solution.x, second.solution.x):
            np.testing.assert_array_equal(xa, xb, err_msg=f"{first.method} on {first.task}: x differs {what}")
    if first.history is not None and second.history is not None:
        for figure in ("iteration", "error", "smoothness"):
            np.testing.assert_array_equal(
                getattr(first.history, figure),
                getattr(second.history, figure),
                err_msg=f"{first.method} on {first.task}: the history's {figure} differs {what}",
            )


def check_meets_constraints(method_name: str, task_name: str) -> None:
    """The solution is ``satisfied`` as the workbench measures it; for a declared known failure
    that applies to the defaults (:func:`~workbench.interface.method.known_failure`), it has the declared
    status and a ``max_error`` within the declared range."""
    result = solved(method_name, task_name)
    row = result.row()
    failure = known_failure(get(method_name), task_name, result.params)
    if failure is None:
        why = f" ({row['message']})" if row["message"] else ""
        assert row["status"] == "satisfied", (
            f"{method_name} on {task_name}: {row['status']}, max_error {row['max_error']:.3g}{why}"
        )
        return
    assert row["status"] != "satisfied", (
        f"{method_name} on {task_name} is declared a known failure ({failure.reason}) but satisfied it "
        f"(max_error {row['max_error']:.3g}): remove the declaration"
    )
    assert row["status"] == failure.status, (
        f"{method_name} on {task_name}: declared {failure.status}, got {row['status']} ({row['message']})"
    )
    if failure.status == "not_satisfied":
        lo, hi = failure.max_error
        assert lo <= row["max_error"] <= hi, (
            f"{method_name} on {task_name}: max_error {row['max_error']:.4g} outside the declared known "
            f"failure's range [{lo:.4g}, {hi:.4g}]"
        )


def check_within_bounds(method_name: str, task_name: str) -> None:
    """Every returned posture lies within the plant's articulatory bounds."""
    task = load_task(task_name)
    result = solved(method_name, task_name)
    postures = _postures(task, result.solution)
    if postures is None:
        return  # the method failed, or returned no postures of the task: check_meets_constraints judges it
    for j, x in enumerate(postures):  # a row failed for a posture out of bounds still has them
        below = np.argwhere(x < task.plant.lower - BOUNDS_SLACK)
        above = np.argwhere(x > task.plant.upper + BOUNDS_SLACK)
        assert not below.size, f"{method_name} on {task_name}: sequence {j}, step and unit {below[0]} below its bound"
        assert not above.size, f"{method_name} on {task_name}: sequence {j}, step and unit {above[0]} above its bound"


def _postures(task: Task, solution: Solution | None) -> list[np.ndarray] | None:
    """The postures of a solution the method did not call failed, per sequence ``(n, dof)``, or
    ``None`` where there are none of the task's shapes."""
    if not isinstance(solution, Solution) or solution.status == "failed":
        return None
    if not isinstance(solution.x, (list, tuple)) or len(solution.x) != len(task.sequences):
        return None
    try:
        postures = [np.asarray(x, dtype=float) for x in solution.x]
    except (TypeError, ValueError):
        return None
    shapes = [(len(sequence), task.plant.dof) for sequence in task.sequences]
    return postures if [x.shape for x in postures] == shapes else None


def check_deterministic(method_name: str, task_name: str) -> None:
    """A new instance with the same seed gives the same trajectory and result columns (but
    time)."""
    first = solved(method_name, task_name)
    _same_rows(first, run(make(method_name), load_task(task_name), seed=0), "between two instances")


def check_solving_again(method_name: str, task_name: str) -> None:
    """The same instance solving the same task again gives the same result (what it learned in
    the first call does not leak into the second) and leaves its parameters unchanged."""
    method, first = _solved(method_name, task_name, 0)
    params = method.param_dict()
    second = run(method, load_task(task_name), seed=0)
    _same_rows(first, second, "when the same instance solves again")
    assert method.param_dict() == params, f"{method_name}: solving changed its parameters"


def check_reuse(method_name: str, task_name: str) -> None:
    """For a ``reusable`` method: an instance that has solved another task first (``cyclic-square``,
    or ``line-a`` for it; on the same plant as most standard tasks, on another for the rest) gives
    a fresh instance's rows, and its history's seconds run within the solve's time, what it
    reused charged to them."""
    other = "line-a" if task_name == "cyclic-square" else "cyclic-square"
    method, _ = _solved(method_name, other, 0)
    again = run(method, load_task(task_name), seed=0)
    _same_rows(solved(method_name, task_name), again, f"after the instance solved {other}")
    if again.history is not None and len(again.history):
        seconds = again.history.seconds
        assert np.all(np.diff(seconds) >= 0) and seconds[-1] <= again.wall_s, (
            f"{method_name} on {task_name}: after {other}, the history's seconds do not run within the solve's "
            f"{again.wall_s:.3g} s"
        )


def check_history(method_name: str, task_name: str) -> None:
    """The history is consistent with the solution: its last record holds the returned
    trajectory (so the workbench's last evaluated error is the row's ``max_error``), and its
    iterations and seconds run forward within the solve's time."""
    result = solved(method_name, task_name)
    row, history, solution = result.row(), result.history, result.solution
    if row["status"] == "failed":
        return  # no trajectory to hold the history to; check_meets_constraints judges it
    assert history is not None and len(history), f"{method_name} on {task_name}: no history records"
    last = solution.history[-1]
    for j, x in enumerate(solution.x):
        assert last.x[j] is not None, f"{method_name} on {task_name}: the last record leaves sequence {j} out"
        np.testing.assert_array_equal(
            last.x[j],
            x,
            err_msg=f"{method_name} on {task_name}: the last record's sequence {j} is not the returned trajectory",
        )
    assert history.error[-1] == row["max_error"], (
        f"{method_name} on {task_name}: last record's error {history.error[-1]} != max_error {row['max_error']}"
    )
    assert np.all(np.diff(history.iteration) >= 0), f"{method_name} on {task_name}: iterations go back"
    seconds = history.seconds
    assert np.all(np.isfinite(seconds)), f"{method_name} on {task_name}: a record has no seconds"
    assert np.all(np.diff(seconds) >= 0) and 0 <= seconds[0] and seconds[-1] <= result.wall_s, (
        f"{method_name} on {task_name}: seconds {seconds[0]:.3g} .. {seconds[-1]:.3g} do not run forward "
        f"within the solve"
    )


def check_solve_many(method_name: str, task_name: str) -> None:
    """For a ``batched`` method: a seed solved in a batch with another (seeds 1 and 0, in that
    order) gets the numbers of its own ``solve``."""
    alone = solved(method_name, task_name)
    batched = run_many(make(method_name), load_task(task_name), [1, 0])[1]
    _same_rows(alone, batched, "between solve and solve_many")


CHECKS: tuple[Check, ...] = (
    check_meets_constraints,
    check_within_bounds,
    check_deterministic,
    check_solving_again,
    check_reuse,
    check_history,
    check_solve_many,
)
"""Every check, run for every method on every task."""


def applicable(check: Check, method_name: str) -> bool:
    """Whether ``check`` applies to the method (:func:`check_solve_many` to ``batched`` ones,
    :func:`check_reuse` to ``reusable`` ones)."""
    if check is check_solve_many:
        return get(method_name).batched
    if check is check_reuse:
        return get(method_name).reusable
    return True


@dataclass(frozen=True)
class CheckResult:
    """One check of one method on one task: whether it passed, and why not."""

    check: str
    task: str
    passed: bool
    detail: str = ""


def check_method(
    method_name: str, tasks: Iterable[str] | None = None, checks: Iterable[Check] = CHECKS
) -> list[CheckResult]:
    """Run ``checks`` for ``method_name`` on ``tasks`` (every standard task by default);
    a failing check's result carries its message, a crashing one its exception."""
    get(method_name)  # an unknown name fails here, in one line
    results = []
    tasks = standard_task_names() if tasks is None else list(tasks)
    if not tasks:
        raise WorkbenchError("no tasks to check")
    for task in tasks:
        load_task(task)  # a bad task fails here
        for check in (check for check in checks if applicable(check, method_name)):
            try:
                check(method_name, task)
            except AssertionError as error:
                results.append(CheckResult(check.__name__, task, False, _first_line(str(error))))
            except Exception as error:  # a check that crashes is a failed check, with its reason
                results.append(CheckResult(check.__name__, task, False, f"{type(error).__name__}: {error}"))
            else:
                results.append(CheckResult(check.__name__, task, True))
    return results


def _first_line(text: str) -> str:
    lines = [line.strip() for line in text.strip().splitlines() if line.strip()]
    return lines[0] if lines else "assertion failed"


def parametrize_with_checks(methods: Iterable[str], tasks: Iterable[str] | None = None) -> Any:
    """A ``pytest.mark.parametrize`` over every check x method x task, with readable ids, for a
    test ``(check, method, task)`` that calls ``check(method, task)``."""
    import pytest

    cases = [
        (check, method, task)
        for method in methods
        for task in (tasks or standard_task_names())
        for check in CHECKS
        if applicable(check, method)
    ]
    return pytest.mark.parametrize("check, method, task", cases, ids=[f"{c.__name__}[{m}-{t}]" for c, m, t in cases])
