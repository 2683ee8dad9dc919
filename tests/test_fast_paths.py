"""The fast paths held to the implementations they stand in for: the robots' closed-form
batched kinematics to Pinocchio, the batched pseudoinverse to the per-step method, the per-step
method's equality rows to the general rows, and the per-step history to its definition."""

from __future__ import annotations

import numpy as np
import pytest

from methods.pseudoinverse import Pseudoinverse, PseudoinverseParams, solve_batch
from workbench import load_task
from workbench.constraints import TargetConstraint
from workbench.functions import Components
from workbench.metrics import smoothness, step_errors
from workbench.residuals import EqualityRows, GeneralRows, step_rows
from workbench.stepwise import stepwise_history
from workbench.task import ArticulatoryConstraint, Sequence, Task

PLANTS = ("cyclic-square", "two-arm", "planar-2link-arc")  # tasks naming each Pinocchio plant


@pytest.mark.parametrize("task_name", PLANTS)
def test_batch_kinematics_equal_pinocchio(task_name):
    robot = load_task(task_name).plant
    x = np.random.default_rng(0).uniform(-1, 1, (200, robot.dof))
    y, J = robot.batch_jacobian(x)
    np.testing.assert_allclose(y, robot.fk(x), rtol=0, atol=1e-12)
    np.testing.assert_allclose(J, robot.jacobian(x), rtol=0, atol=1e-12)
    np.testing.assert_allclose(robot.batch_fk(x), y, rtol=0, atol=0)
    np.testing.assert_allclose(robot.batch_fk(x[7]), robot.fk(x[7]), rtol=0, atol=1e-12)


def test_batch_kinematics_do_not_depend_on_the_batch():
    robot = load_task("two-arm").plant
    x = np.random.default_rng(1).uniform(-1, 1, (50, robot.dof))
    whole = robot.batch_fk(x)
    for n in (0, 13, 49):
        np.testing.assert_array_equal(robot.batch_fk(x[n:n + 1])[0], whole[n])


@pytest.mark.parametrize("params, atol", [(PseudoinverseParams(), 1e-12),
                                          (PseudoinverseParams(nullspace_gain=0.3), 1e-8)],
                         ids=["plain", "nullspace"])
def test_solve_batch_equals_the_per_step_method(params, atol):
    """Equal to 1e-12; with a null-space pull, which moves the posture at every iteration until
    the error is below the tolerance, a rounding difference can stop one solver an iteration
    after the other (seen: 3e-9 on one unit of one target), hence 1e-8 there."""
    robot = load_task("cyclic-square").plant
    rng = np.random.default_rng(2)
    targets = robot.fk(rng.uniform(-1, 1, (60, robot.dof)))
    batch = solve_batch(robot, targets, params=params)
    method = Pseudoinverse(params)
    for target, x, error in zip(targets, batch.x, batch.error):
        task = Task("one", robot, (Sequence("s", (TargetConstraint.build(target),)),))
        single = method.solve(task, 0).x[0][0]
        np.testing.assert_allclose(x, single, rtol=0, atol=atol)
        assert error == pytest.approx(np.linalg.norm(target - robot.fk(x)), abs=1e-14)
    assert np.all(np.abs(batch.x) <= 1.0)


def test_solve_batch_from_given_starts_and_damped():
    robot = load_task("two-arm").plant
    rng = np.random.default_rng(3)
    targets = robot.fk(rng.uniform(-1, 1, (20, robot.dof)))
    x0 = rng.uniform(-1, 1, (20, robot.dof))
    found = solve_batch(robot, targets, x0, PseudoinverseParams(damping=0.01, max_iterations=300))
    assert np.median(found.error) < 1e-9 and np.all(np.abs(found.x) <= 1.0)


def test_solve_batch_refuses_bad_input():
    robot = load_task("cyclic-square").plant
    with pytest.raises(ValueError, match="targets must be a finite"):
        solve_batch(robot, np.zeros((3, 4)))
    with pytest.raises(ValueError, match="x0 must have shape"):
        solve_batch(robot, np.zeros((3, 2)), np.zeros((2, 6)))


def one_step(robot, target) -> Task:
    return Task("one", robot, (Sequence("s", (TargetConstraint.build(target),)),))


def test_step_rows_takes_the_equality_rows_only_where_they_apply():
    robot = load_task("cyclic-square").plant
    target = robot.fk(np.zeros(robot.dof))
    task = one_step(robot, target)
    assert isinstance(step_rows(task, task.sequences[0].steps[0]), EqualityRows)
    caps = ArticulatoryConstraint(Components([0]), TargetConstraint.build([0.2], kinds=["le"]))
    others = [Task("one", robot, task.sequences, gain=np.diag([2.0, 1.0])),
              Task("one", robot, task.sequences, constraints=(caps,)),
              Task("one", robot, (Sequence("s", (TargetConstraint.build(target, kinds=["eq", "le"]),)),)),
              load_task("two-arm")]  # buttons
    for other in others:
        assert isinstance(step_rows(other, other.sequences[0].steps[0]), GeneralRows)


@pytest.mark.parametrize("task_name", ("cyclic-square", "two-arm"))
def test_equality_rows_equal_the_general_rows(task_name):
    robot = load_task(task_name).plant
    rng = np.random.default_rng(4)
    for x in rng.uniform(-1, 1, (20, robot.dof)):
        task = one_step(robot, robot.fk(rng.uniform(-1, 1, robot.dof)))
        step = task.sequences[0].steps[0]
        fast, general = EqualityRows(robot, step.lower).residual(x), GeneralRows(task, step).residual(x)
        for field in ("residual", "weighted", "jacobian"):
            np.testing.assert_array_equal(getattr(fast, field), getattr(general, field))
        assert fast.error == pytest.approx(general.error, rel=1e-15)
        assert EqualityRows(robot, step.lower).error(x) == pytest.approx(GeneralRows(task, step).error(x), rel=1e-15)


@pytest.mark.parametrize("task_name", ("cyclic-square", "two-arm"))
def test_fast_single_step_equals_the_general_path(task_name, monkeypatch):
    """Reachable targets, targets at the edge of the workspace (units near their bounds) and
    unreachable ones beyond it, from random starts: every iterate of the fast path equals the
    general path's to 1e-12, and the bounds are met and active."""
    robot = load_task(task_name).plant
    rng = np.random.default_rng(5)
    edge = robot.fk(np.sign(rng.uniform(-1, 1, (20, robot.dof))) * rng.uniform(0.9, 1, (20, robot.dof)))
    targets = np.vstack([robot.fk(rng.uniform(-1, 1, (20, robot.dof))), edge, 1.2 * edge])
    starts = rng.uniform(-1, 1, targets.shape[:1] + (robot.dof,))
    method = Pseudoinverse()
    tasks = [one_step(robot, target) for target in targets]
    fast = [method._solve_step(task, task.sequences[0].steps[0], x0) for task, x0 in zip(tasks, starts)]
    monkeypatch.setattr("methods.pseudoinverse.step_rows", GeneralRows)
    clamped = 0
    for task, x0, fast_path in zip(tasks, starts, fast):
        general_path = method._solve_step(task, task.sequences[0].steps[0], x0)
        assert len(fast_path) == len(general_path)
        np.testing.assert_allclose(np.stack(fast_path), np.stack(general_path), rtol=0, atol=1e-12)
        assert np.all(np.abs(np.stack(fast_path)) <= 1.0)
        clamped += np.any(np.abs(np.stack(fast_path)) == 1.0)
    assert clamped >= 10  # the bounds were active


@pytest.mark.parametrize("task_name", ("cyclic-square", "cyclic-square-cw", "two-arm"))
def test_stepwise_history_equals_its_definition(task_name):
    """Record k's figures are step_errors and smoothness at every step's k-th posture, exactly."""
    task = load_task(task_name)
    solution = Pseudoinverse(PseudoinverseParams(start="random")).solve(task, 1)
    paths = [[[row] for row in xs] for xs in solution.x]  # per step its posture, after made-up iterates
    rng = np.random.default_rng(6)
    for steps in paths:
        for path in steps:
            path[:0] = [np.clip(path[-1] + rng.normal(0, 0.01, path[-1].shape), -1, 1)
                        for _ in range(rng.integers(0, 4))]
    history = stepwise_history(task, paths)
    for k, record in enumerate(history):
        xs = [np.stack([path[min(k, len(path) - 1)] for path in steps]) for steps in paths]
        assert record.error == max(step_errors(task, s, x).max() for s, x in zip(task.sequences, xs))
        assert record.smoothness == smoothness(xs, task.sequences)
