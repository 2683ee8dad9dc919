"""The fast paths held to the implementations they stand in for: the robots' closed-form
batched kinematics to Pinocchio, and the batched pseudoinverse to the per-step method."""

from __future__ import annotations

import numpy as np
import pytest

from methods.pseudoinverse import Pseudoinverse, PseudoinverseParams, solve_batch
from workbench import load_task
from workbench.constraints import TargetConstraint
from workbench.task import Sequence, Task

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
