"""The continuity columns (``max_step``, ``path_length_joint``, ``drift``) against hand
computations, and each method's repetition of a cycle against an independent one."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from workbench import Solution, load_task, make, run
from workbench.interface.method import Method
from workbench.interface.stepwise import performer, repeated, solve_stepwise
from workbench.measure.metrics import REPEATS, judge
from workbench.model.constraints import TargetConstraint
from workbench.model.plants import LinearPlant
from workbench.model.task import Sequence, Task

X = np.array([[0.0, 0.0], [0.3, 0.4], [0.3, 1.4]])  # steps of length 0.5 and 1; closing step sqrt(0.09 + 1.96)


def _task(cyclic: bool) -> Task:
    steps = tuple(TargetConstraint.build(row) for row in X)
    return Task("t", LinearPlant(np.eye(2), lower=-2.0, upper=2.0), (Sequence("s", steps, cyclic=cyclic),))


def test_max_step_and_path_length_by_hand():
    closing = np.sqrt(0.3**2 + 1.4**2)
    for cyclic, longest, length in ((False, 1.0, 1.5), (True, closing, 1.5 + closing)):
        metrics, _ = judge(_task(cyclic), Solution(x=[X]))
        assert metrics.max_step == pytest.approx(longest, rel=1e-15)
        assert metrics.path_length_joint == pytest.approx(length, rel=1e-15)  # q = x for a linear plant


def test_drift_is_the_largest_distance_between_the_first_and_the_repeated_cycle():
    later = X + np.array([[0.0, 0.1], [0.3, 0.4], [0.0, 0.0]])  # step 2 moved by 0.5
    assert judge(_task(True), Solution(x=[X]), repeated=[later])[0].drift == pytest.approx(0.5, rel=1e-15)
    assert judge(_task(True), Solution(x=[X]), repeated=[X])[0].drift == 0.0
    assert np.isnan(judge(_task(True), Solution(x=[X]))[0].drift)  # the method did not repeat
    assert np.isnan(judge(_task(False), Solution(x=[X]), repeated=[None])[0].drift)  # nothing cyclic


@pytest.mark.parametrize("method", ["pseudoinverse", "jacobian-transpose"])
def test_a_per_step_method_repeats_as_if_the_sequence_were_performed_on(method):
    """Its REPEATS-th cycle is the last cycle of the unrolled sequence (REPEATS copies, not
    cyclic) solved by the same per-step frame: warm-started cycle after cycle."""
    task = load_task("cyclic-square")
    solver = make(method)
    solution = solver.solve(task, 0)
    (repeated,) = solver.repeat(task, [solution], REPEATS)
    sequence = task.sequences[0]
    unrolled = Sequence("unrolled", sequence.steps * REPEATS, cyclic=False)
    whole = solve_stepwise(dataclasses.replace(task, sequences=(unrolled,)), 0, "center", solver.solve_step)
    np.testing.assert_array_equal(repeated[0], whole.x[0][-len(sequence) :])
    np.testing.assert_array_equal(solution.x[0], whole.x[0][: len(sequence)])


def test_a_peer_repeats_its_step_loop_too():
    """pink's 10th cycle is the last of the unrolled sequence solved by its own step solver."""
    pytest.importorskip("pink")
    task, solver = load_task("cyclic-square"), make("pink")
    solution = solver.solve(task, 0)
    (repeated,) = solver.repeat(task, [solution], REPEATS)
    sequence = task.sequences[0]
    unrolled = Sequence("unrolled", sequence.steps * REPEATS, cyclic=False)
    whole = solve_stepwise(dataclasses.replace(task, sequences=(unrolled,)), 0, "center", solver.step_solver(task, 0))
    np.testing.assert_array_equal(repeated[0], whole.x[0][-len(sequence) :])


def test_the_learner_repeats_by_running_on_and_trajopt_by_replaying():
    task = load_task("cyclic-square")
    learner = make("sequential-network", model_trials=200, trials=50)
    solutions = learner.solve_many(task, [0, 1])
    repeated = learner.repeat(task, solutions, 3)
    (run_on,) = learner.recall(task, n_steps=3 * len(task.sequences[0]))
    for b, solution in enumerate(solutions):
        np.testing.assert_array_equal(run_on[b, :4], solution.x[0])  # the recall is the first period
        np.testing.assert_array_equal(repeated[b][0], run_on[b, 8:])
    planner = make("trajopt")
    plan = planner.solve(task, 0)
    assert planner.repeat(task, [plan], REPEATS)[0][0] is plan.x[0]


class BadRepeat(Method):
    """Solves a linear task exactly, and repeats it wrongly in one of two ways."""

    name = "bad-repeat"

    def __init__(self, how: str) -> None:
        super().__init__()
        self.how = how

    def solve(self, task: Task, seed: int) -> Solution:
        return Solution(x=[X.copy()])

    def repeat(self, task: Task, solutions: list[Solution], cycles: int):
        if self.how == "raise":
            raise RuntimeError("no")
        return [[X[:2]] for _ in solutions]


@pytest.mark.parametrize(
    "how, words",
    [("raise", "repeating the cycles failed (RuntimeError: no"), ("shape", "do not fit the cyclic sequences")],
)
def test_a_repetition_that_fails_leaves_the_row_and_says_so(how, words):
    result = run(BadRepeat(how), _task(True), 0, drift=True)
    assert result.metrics.status == "satisfied" and np.isnan(result.metrics.drift)
    assert words in result.metrics.message


def test_a_failed_solution_is_not_repeated_nor_blamed():
    """direct-inverse cannot take the tool-down circle's inequality: a failed row, whose message is
    the method's reason alone (its empty solution has nothing to repeat)."""
    result = run(make("direct-inverse"), load_task("panda-circle"), 0, drift=True)
    assert result.metrics.status == "failed" and np.isnan(result.metrics.drift)
    assert "cannot express the 'le' component" in result.metrics.message
    assert "contract" not in result.metrics.message


@pytest.mark.parametrize("method", ["pseudoinverse", "jacobian-transpose"])
def test_the_repetition_stops_exactly_when_a_cycle_ends_where_the_one_before_did(method):
    """A deterministic per-step method's cycles stop once one ends on the posture the one before
    ended on; what it returns is bit for bit the 10th performance of the loop that never stops,
    and it performed fewer cycles (on a linear plant the postures settle on an exact cycle)."""
    task, solver = _task(True), make(method)
    solution = solver.solve(task, 0)
    perform, performed = solver.sequence_solver(task, 0), []

    def counted(task, sequence, x):
        performed.append(1)
        return perform(task, sequence, x)

    (early,) = repeated(task, solution, REPEATS, counted, deterministic=True)
    stopped = len(performed)
    (full,) = repeated(task, solution, REPEATS, counted, deterministic=False)
    assert len(performed) - stopped == REPEATS - 1  # the loop that never stops
    assert stopped < REPEATS - 1
    np.testing.assert_array_equal(early[0], full[0])


@pytest.mark.parametrize("n", [4, 256])
@pytest.mark.parametrize("name", ["pseudoinverse", "jacobian-transpose"])
def test_the_compiled_sequence_is_the_step_loop_to_the_bit(name, n):
    """The per-step methods perform a sequence of compiled steps in one call
    (:func:`methods.newton.solve_sequence`, :func:`methods.jacobian_transpose.descend_sequence`):
    the same postures, iteration by iteration, as its steps solved one at a time from the step
    before."""
    task = load_task("cyclic-square")
    circle = task.plant.fk(np.zeros(task.plant.dof)) + 0.2 * np.stack(
        [np.cos(np.linspace(0, 2 * np.pi, n, endpoint=False)), np.sin(np.linspace(0, 2 * np.pi, n, endpoint=False))], 1
    )
    sequence = Sequence("circle", tuple(TargetConstraint.build(y) for y in circle), cyclic=True)
    task = dataclasses.replace(task, sequences=(sequence,))
    solver, x0 = make(name), np.full(task.plant.dof, 0.1)
    whole = solver.sequence_solver(task, 0)(task, sequence, x0)
    steps = performer(solver.solve_step)(task, sequence, x0)
    np.testing.assert_array_equal(whole.counts, steps.counts)
    np.testing.assert_array_equal(whole.visited, steps.visited)
    assert whole.counts.sum() > n  # the steps iterated


def test_drift_is_measured_when_asked_and_its_seconds_kept():
    """``run`` and ``solve`` leave the repetition out unless asked (a study's rows ask)."""
    task, solver = load_task("cyclic-square"), make("pseudoinverse")
    plain, asked = run(solver, task, 0), run(solver, task, 0, drift=True)
    assert np.isnan(plain.metrics.drift) and np.isnan(plain.repeat_s)
    assert asked.metrics.drift >= 0 and asked.repeat_s > 0
    same = dict(drift=0.0, seconds_to_tol=0.0)  # the rest is the same row
    assert dataclasses.replace(plain.metrics, **same) == dataclasses.replace(asked.metrics, **same)
    assert np.isnan(run(solver, load_task("line-a"), 0, drift=True).repeat_s)  # nothing cyclic to repeat
