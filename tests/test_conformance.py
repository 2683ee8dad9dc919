"""Every registered method on every standard task passes the conformance checks
(:mod:`workbench.testing`); and the checks catch the faults they are written for."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from workbench import HistoryRecord, KnownFailure, Method, Solution, available, register
from workbench.testing import (
    check_history,
    check_meets_constraints,
    check_method,
    check_solve_many,
    check_solving_again,
    check_within_bounds,
    parametrize_with_checks,
)

SLOW = {
    "direct-inverse": {
        "planar-2link-arc",
        "toy-linear",
        "two-arm",
        "cyclic-square",
        "cyclic-square-cw",
        "line-a",
        "shifted-square",
        "four-squares",
    },
    "sequential-network": {
        "two-arm",
        "planar-2link-arc",
        "four-squares",
        "line-b",
        "line-a",
        "cyclic-square",
        "cyclic-square-cw",
        "shifted-square",
    },
    "jacobian-transpose": {"shifted-square", "cyclic-square-cw", "two-arm", "cyclic-square"},
    "trajopt": {"two-arm", "four-squares"},
}
"""The methods' tasks whose checks are marked ``slow`` (run by ``.ci/run``'s ``pytest -m slow``):
over about 2 s of their checks' solves on two quiet cores each (the learners train a network per
solve; ``--durations``, 2026-12-24: 160 of the module's 170 s), and the direct inverse on every
task but line-b. Every method keeps every check on its other tasks in the default run."""


def conformance_cases(methods: list[str]):
    """:func:`parametrize_with_checks` over ``methods``, each case of a method's task in
    :data:`SLOW` marked ``slow``, and the checks of one method on one task sent to one
    pytest-xdist worker (an ``xdist_group``): they share its seed-0 row, solved once a process
    (:func:`workbench.testing.solved`)."""
    parametrize = parametrize_with_checks(methods)
    names, cases = parametrize.args
    params = []
    for (check, method, task), name in zip(cases, parametrize.kwargs["ids"], strict=True):
        marks = [pytest.mark.xdist_group(f"conformance-{method}-{task}")]
        if task in SLOW.get(method, ()):
            marks.append(pytest.mark.slow)
        params.append(pytest.param(check, method, task, id=name, marks=marks))
    return pytest.mark.parametrize(names, params)


@conformance_cases([name for name in available() if not name.startswith("test-")])
def test_conformance(check, method, task):
    check(method, task)


def test_a_known_failure_states_the_range_of_its_error():
    with pytest.raises(ValueError, match=r"needs max_error=\(lo, hi\)"):
        KnownFailure("misses")
    with pytest.raises(ValueError, match="finite range"):
        KnownFailure("misses", max_error=(0.1, float("inf")))


@dataclasses.dataclass(frozen=True)
class _Offset:
    offset: float = 0.0


class _Centre(Method):
    """Every step at the centre of the bounds, with a history whose last record is that."""

    Params = _Offset

    def trajectory(self, task):
        return [np.full((len(s), task.plant.dof), self.params.offset) for s in task.sequences]

    def solve(self, task, seed):
        xs = self.trajectory(task)
        return Solution(x=xs, history=[HistoryRecord(1, tuple(xs), 0.0)])


@register("test-leaky")
class Leaky(_Centre):
    """Moves a little further on every call: state leaks between calls."""

    def solve(self, task, seed):
        self.calls_ = getattr(self, "calls_", 0) + 1
        xs = [x + 1e-3 * self.calls_ for x in self.trajectory(task)]
        return Solution(x=xs, history=[HistoryRecord(1, tuple(xs), 0.0)])


@register("test-stale-history")
class StaleHistory(_Centre):
    """Returns one trajectory and records another."""

    def solve(self, task, seed):
        xs = self.trajectory(task)
        return Solution(x=xs, history=[HistoryRecord(1, tuple(x + 0.1 for x in xs), 0.0)])


@register("test-known")
class Known(_Centre):
    """Declares line-a a known failure with a range its error (about 0.36) falls in."""

    known_failures = {
        "line-a": KnownFailure("stands still", max_error=(0.3, 0.4)),
        "line-b": KnownFailure("stands still", max_error=(0.0, 0.1)),
        "toy-linear": KnownFailure("stands still", status="failed"),
    }


def test_the_checks_catch_what_they_are_written_for():
    with pytest.raises(AssertionError, match="differs when the same instance solves again"):
        check_solving_again("test-leaky", "line-a")
    with pytest.raises(AssertionError, match="is not the returned trajectory"):
        check_history("test-stale-history", "line-a")
    check_meets_constraints("test-known", "line-a")  # as declared
    with pytest.raises(AssertionError, match=r"outside the declared known failure's range \[0, 0.1\]"):
        check_meets_constraints("test-known", "line-b")
    with pytest.raises(AssertionError, match="declared failed, got not_satisfied"):
        check_meets_constraints("test-known", "toy-linear")


def test_a_known_failure_that_starts_passing_fails_the_check():
    @register("test-stale-declaration")
    class Stale(_Centre):
        known_failures = {"toy-linear": KnownFailure("it never worked", max_error=(0.1, 1.0))}

        def trajectory(self, task):
            return [np.array([[1.0, 0.6, 0.0], [1.0, 0.4, 0.0]])]

    with pytest.raises(AssertionError, match="declared a known failure .* but satisfied it"):
        check_meets_constraints("test-stale-declaration", "toy-linear")


def test_check_method_reports_every_check_without_raising():
    results = check_method("test-stale-history", ["line-a"])
    failed = {r.check for r in results if not r.passed}
    assert "check_history" in failed and "check_meets_constraints" in failed
    assert any(r.passed for r in results) and all(r.task == "line-a" for r in results)


@register("test-outside")
class Outside(_Centre):
    """One unit a little past its upper bound."""

    def trajectory(self, task):
        xs = super().trajectory(task)
        xs[0][0, 0] = task.plant.upper[0] + 1e-3
        return xs


@register("test-bad-batch")
class BadBatch(_Centre):
    """Batched, but each seed's answer depends on the batch it is in."""

    batched = True

    def solve_many(self, task, seeds):
        return [_Centre(_Offset(1e-3 * len(seeds))).solve(task, seed) for seed in seeds]


def test_the_bounds_and_batch_checks_catch_their_faults():
    with pytest.raises(AssertionError, match="step and unit .* above its bound"):
        check_within_bounds("test-outside", "line-a")
    with pytest.raises(AssertionError, match="differs between solve and solve_many"):
        check_solve_many("test-bad-batch", "line-a")
