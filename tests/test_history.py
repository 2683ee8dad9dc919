"""Histories as trajectories: every record evaluated by the workbench with the row's functions."""

from __future__ import annotations

import gc
from dataclasses import replace

import numpy as np
import pytest

from workbench import (
    HistoryRecord,
    Method,
    Solution,
    load_task,
    register,
    run,
    standard_task_names,
)
from workbench.measure.history import Recording, recording
from workbench.measure.metrics import evaluate_history, judge, step_errors
from workbench.model.temporal import smoothness

OPTIMUM = (np.array([[1.0, 0.6, 0.0], [1.0, 0.4, 0.0]]),)  # toy-linear's best trajectory


def toy_errors(x: np.ndarray) -> float:
    """toy-linear's largest step error by hand: |x1 + x2 - 1.6| at step 1, |x2 + x3 - 0.4| at 2."""
    return max(abs(x[0, 0] + x[0, 1] - 1.6), abs(x[1, 1] + x[1, 2] - 0.4))


def test_records_are_evaluated_and_the_first_within_tolerance_is_the_row_s():
    task = load_task("toy-linear")
    near = (OPTIMUM[0] + [[0.02, 0.0, 0.0], [0.0, 0.0, 0.0]],)  # step 1 misses by 0.02
    close = (OPTIMUM[0] + [[0.004, 0.0, 0.0], [0.0, 0.0, 0.0]],)  # within the tolerance 0.01
    history = [
        HistoryRecord(1, (np.zeros((2, 3)),), 0.1),
        HistoryRecord(2, near, 0.2),
        HistoryRecord(3, close, 0.3),
        HistoryRecord(4, OPTIMUM, 0.4),
    ]
    metrics, evaluated = judge(task, Solution(x=list(OPTIMUM), history=history))
    np.testing.assert_allclose(evaluated.error, [toy_errors(r.x[0]) for r in history], atol=1e-15)
    assert (metrics.iterations, metrics.iterations_to_tol, metrics.seconds_to_tol) == (4, 3, 0.3)
    assert evaluated.error[-1] == metrics.max_error and evaluated.smoothness[-1] == metrics.smoothness
    assert evaluated.objective[-1] == metrics.objective
    # the best feasible objective so far: records 3 and 4 are within the tolerance
    assert np.isnan(evaluated.best_objective[:2]).all()
    assert evaluated.best_objective[3] == min(evaluated.objective[2:])


def test_a_compact_record_stands_for_the_latest_of_its_kind():
    task = load_task("line-a")
    two = replace(task, sequences=(task.sequences[0], replace(task.sequences[0], name="again")))
    rng = np.random.default_rng(0)
    a, b, c, r = (rng.uniform(-1, 1, (5, 6)) for _ in range(4))
    compact = [
        HistoryRecord(1, (a, None), kind="trial"),
        HistoryRecord(2, (None, b), kind="trial"),
        HistoryRecord(2, (r, r), kind="recall"),
        HistoryRecord(3, (c, None), kind="trial"),
    ]
    full = [
        HistoryRecord(1, (a, a), kind="trial"),
        HistoryRecord(2, (a, b), kind="trial"),
        HistoryRecord(2, (r, r), kind="recall"),
        HistoryRecord(3, (c, b), kind="trial"),
    ]
    got, expected = evaluate_history(two, compact), evaluate_history(two, full)
    assert np.isnan(got.error[0]) and np.isnan(got.smoothness[0])  # "again" not performed yet
    np.testing.assert_array_equal(got.error[1:], expected.error[1:])
    np.testing.assert_array_equal(got.smoothness[1:], expected.smoothness[1:])
    np.testing.assert_array_equal(got.objective[1:], expected.objective[1:])


@pytest.mark.parametrize("name", standard_task_names())
def test_a_posture_s_figures_do_not_depend_on_what_it_is_stacked_with(name):
    """The row evaluates the returned trajectory alone, the history stacked with other records:
    the same bits either way, on every plant."""
    task = load_task(name)
    rng = np.random.default_rng(1)
    lower, upper = task.plant.lower, task.plant.upper
    draw = lambda: tuple(rng.uniform(lower, upper, (len(s), task.plant.dof)) for s in task.sequences)  # noqa: E731
    records = [HistoryRecord(k, draw()) for k in range(1, 8)]
    metrics, evaluated = judge(task, Solution(x=list(records[-1].x), history=records))
    assert (evaluated.error[-1], evaluated.smoothness[-1], evaluated.objective[-1]) == (
        metrics.max_error,
        metrics.smoothness,
        metrics.objective,
    )
    stacked = np.stack([r.x[0] for r in records])
    each = [step_errors(task, task.sequences[0], r.x[0]) for r in records]
    np.testing.assert_array_equal(step_errors(task, task.sequences[0], stacked), each)
    np.testing.assert_array_equal(
        smoothness(stacked, task.sequences[0].cyclic),
        [smoothness(r.x[0], task.sequences[0].cyclic) for r in records],
    )


def test_stacked_step_errors_equal_the_constraints_own_errors():
    task = load_task("two-arm")  # buttons on the nearer endpoint
    sequence = task.sequences[0]
    x = np.random.default_rng(2).uniform(-1, 1, (3, len(sequence), task.plant.dof))
    expected = [
        [float(step.error(task.plant.fk(posture))) for step, posture in zip(sequence.steps, block)] for block in x
    ]
    np.testing.assert_allclose(step_errors(task, sequence, x), expected, rtol=0, atol=1e-15)


@pytest.mark.parametrize(
    "history, words",
    [
        ([0.5], "history record 0 is a float"),
        ([HistoryRecord(1, (np.zeros((3, 3)),))], "history record 0, sequence 'toy': x has shape (3, 3)"),
        ([HistoryRecord(1, OPTIMUM, kind="answer")], "history record 0: kind 'answer' is not one of iterate"),
        ([HistoryRecord(1, ())], "history record 0 has 0 sequences"),
        ([HistoryRecord(2, OPTIMUM), HistoryRecord(1, OPTIMUM)], "history record 1: iteration 1 after 2"),
    ],
)
def test_a_malformed_history_fails_the_row_with_its_reason(history, words):
    metrics, evaluated = judge(load_task("toy-linear"), Solution(x=list(OPTIMUM), history=history))
    assert metrics.status == "failed" and words in metrics.message and evaluated is None


def test_a_diverging_record_is_evaluated_as_nan_and_the_row_still_judged():
    history = [HistoryRecord(1, (np.full((2, 3), np.nan),)), HistoryRecord(2, OPTIMUM)]
    metrics, evaluated = judge(load_task("toy-linear"), Solution(x=list(OPTIMUM), history=history))
    assert metrics.status == "satisfied" and np.isnan(evaluated.error[0]) and evaluated.error[1] < 1e-12


def test_only_answers_count_for_iterations_to_tol_and_only_finished_starts_for_the_best_objective():
    """A learner's teacher-forced trial within tolerance is not its answer; an iterate within
    tolerance that its start then leaves is not a finished trajectory."""
    task = load_task("toy-linear")
    close = (OPTIMUM[0] - [[0.004, 0.0, 0.0], [0.0, 0.0, 0.0]],)  # within the bounds, as a solution must be
    far = (np.zeros((2, 3)),)
    history = [
        HistoryRecord(1, close, 0.1, "trial"),
        HistoryRecord(2, far, 0.2, "recall"),
        HistoryRecord(3, close, 0.3, "recall"),
    ]
    metrics, evaluated = judge(task, Solution(x=list(close), history=history))
    assert (metrics.iterations_to_tol, metrics.seconds_to_tol) == (3, 0.3)
    starts = [
        HistoryRecord(1, OPTIMUM, start=0),
        HistoryRecord(2, close, start=0),
        HistoryRecord(3, OPTIMUM, start=1),
        HistoryRecord(4, OPTIMUM, kind="result", start=1),
    ]
    evaluated = judge(task, Solution(x=list(OPTIMUM), history=starts))[1]
    assert np.isnan(evaluated.best_objective[0])  # start 0 goes on from its optimum to a worse end
    assert evaluated.best_objective[1] == evaluated.objective[1] > evaluated.objective[0]
    assert evaluated.best_objective[3] == evaluated.objective[0]


def test_the_stride_keeps_every_kth_record():
    clock = Recording(every=5)
    assert [k for k in range(1, 21) if clock.wants(k)] == [5, 10, 15, 20]
    with pytest.raises(ValueError, match="record_every must be an integer >= 1"):
        Recording(every=0)


@register("test-clocked")
class Clocked(Method):
    """Records its trajectory twice, reading the workbench's clock of the solve."""

    def solve(self, task, seed):
        clock = recording()
        xs = [np.zeros((len(s), task.plant.dof)) for s in task.sequences]
        first = clock.record(1, xs)
        return Solution(
            x=xs, history=[first, clock.record(2 if clock.wants(2) else 1, xs)], info={"every": clock.every}
        )


def test_run_gives_the_method_its_clock_and_stride():
    result = run(Clocked(), load_task("line-a"), 0, record_every=2)
    assert result.solution.info["every"] == 2
    seconds = result.history.seconds
    assert 0 <= seconds[0] <= seconds[1] <= result.wall_s
    assert recording() is not recording()  # outside a run, each call starts a clock of its own


@register("test-collecting")
class Collecting(Method):
    """Keeps a cycle of its own, then reports what the garbage collector can reach during its solve."""

    def solve(self, task, seed):
        mine = []
        mine.append(mine)  # a cycle made by the solve: garbage the solve's collections must reach
        self.frozen = gc.get_freeze_count()
        self.reaches_mine = any(o is mine for o in gc.get_objects())
        return Solution(x=[np.zeros((len(s), task.plant.dof)) for s in task.sequences])


def test_a_solve_s_collections_reach_only_what_the_solve_made_and_what_was_frozen_stays_frozen():
    before = [[] for _ in range(10_000)]  # the process's earlier objects (a long-lived worker's)
    method = Collecting()
    run(method, load_task("line-a"), 0)
    assert method.frozen >= len(before)  # out of the collector's reach while the solve ran
    assert method.reaches_mine  # what the solve made is collected as usual
    assert gc.get_freeze_count() == 0  # and the earlier objects are thawed when it returns
    gc.freeze()  # frozen by somebody else: the run leaves them as they are
    try:
        frozen = gc.get_freeze_count()
        run(method, load_task("line-a"), 0)
        assert method.frozen <= frozen  # nothing more frozen (what refcounting freed leaves the count)
        assert 0 < gc.get_freeze_count() <= frozen  # nor thawed
    finally:
        gc.unfreeze()
