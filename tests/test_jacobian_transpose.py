"""Jacobian-transpose control (eq. 8, footnote 10) against hand computations and finite differences."""

from __future__ import annotations

import numpy as np
import pytest

from methods.jacobian_transpose import descent
from workbench import Sequence, Task, load_task, make, run
from workbench.errors import ParameterError
from workbench.measure.residuals import step_rows
from workbench.model.constraints import TargetConstraint
from workbench.model.functions import SquaredDistance
from workbench.model.plants import load_plant
from workbench.model.task import Criterion, GainSchedule

GAMMA = np.array([[2.0, 0.5], [0.5, 1.0]])  # a full stiffness matrix, symmetric positive definite


def one_step_task(target, kinds=None, gain=None, criteria=()) -> Task:
    """A Manipulator I task of one step."""
    step = TargetConstraint.build(target, kinds=kinds)
    return Task("one-step", load_plant("manipulator-1"), (Sequence("s", (step,)),), gain=gain, criteria=criteria)


def energy(task: Task, x: np.ndarray) -> float:
    """``E = 1/2 (H (y* - c))^T Gamma (H (y* - c)) + 1/2 g |k - k*|^2``, written out independently."""
    step = task.sequences[0].steps[0]
    y = task.plant.fk(x)
    e = step.residual(y)  # H (y* - c(x)): zero on free and met components
    total = 0.5 * float(e @ task.Gamma @ e)
    for criterion in task.criteria:
        k = criterion.function.value(x) - criterion.target
        total += 0.5 * criterion.gain(0) * float(k @ k)
    return total


def test_one_update_is_alpha_J_transpose_Gamma_H_error():
    task = one_step_task([0.3, 0.1], gain=GAMMA)
    alpha = 0.7
    solution = make("jacobian-transpose", step_rule="fixed", alpha=alpha, max_iterations=1).solve(task, 0)
    x0 = np.zeros(6)  # the centre of the bounds
    by_hand = x0 + alpha * task.plant.jacobian(x0).T @ GAMMA @ (np.array([0.3, 0.1]) - task.plant.fk(x0))
    np.testing.assert_allclose(solution.x[0][0], by_hand, rtol=0, atol=1e-15)
    assert len(solution.history) == 1


@pytest.mark.parametrize(
    "target, kinds, gain, criteria",
    [
        ([0.3, 0.1], ["eq", "le"], GAMMA, ()),  # c_2(x) > 0.1 at the test posture: the 'le' row is in force
        ([0.3, np.nan], None, None, ()),  # a don't-care drops out
        ([0.3, 0.1], None, None, (Criterion(SquaredDistance(), 0.0, GainSchedule(0.2, "constant")),)),
    ],
    ids=["full-gamma-with-inequality", "free-component", "with-criterion"],
)
def test_direction_is_minus_the_gradient_of_E(target, kinds, gain, criteria):
    task = one_step_task(target, kinds, gain, criteria)
    x = np.array([0.1, 0.3, 0.4, -0.2, 0.3, 0.5])
    assert task.plant.fk(x)[1] > 0.1  # the inequality is violated here, so its row is active
    d = descent(task, step_rows(task, task.sequences[0].steps[0]), x, 0)
    h = 1e-6
    gradient = np.array([(energy(task, x + h * u) - energy(task, x - h * u)) / (2 * h) for u in np.eye(6)])
    np.testing.assert_allclose(d.direction, -gradient, rtol=1e-7, atol=1e-9)
    assert d.energy == pytest.approx(energy(task, x), rel=1e-12)


def test_armijo_steps_never_increase_E():
    task = one_step_task([0.6, -0.3])  # Gamma = I: E = |H (y* - c)|^2 / 2, so the error is monotone too
    errors = list(run(make("jacobian-transpose"), task, 0).history.error)
    assert all(later <= earlier for earlier, later in zip(errors, errors[1:]))
    assert errors[-1] <= 1e-6 and len(errors) < 100


def test_bounds_are_kept_when_the_target_is_out_of_reach():
    task = one_step_task([1.5, 1.5])  # beyond the base's reach plus the arm's length
    row = run(make("jacobian-transpose"), task, 0).row()
    solution = make("jacobian-transpose").solve(task, 0)
    x = solution.x[0]
    assert np.all(x >= -1) and np.all(x <= 1)
    assert np.allclose(x[0, :2], 1.0)  # the base is pushed to its corner and held there
    assert row["status"] == "not_satisfied" and row["iterations"] < 2000  # stops at the stationary point


def test_fixed_small_step_solves_toy_linear_and_a_large_one_oscillates():
    toy = load_task("toy-linear")
    assert run(make("jacobian-transpose", step_rule="fixed", alpha=0.5), toy, 0).row()["status"] == "satisfied"
    # alpha = 1 makes alpha * |c_i|^2 = 2 on each row: the literal rule bounces between the bounds
    assert (
        run(make("jacobian-transpose", step_rule="fixed", alpha=1.0, max_iterations=50), toy, 0).row()["status"]
        == "not_satisfied"
    )


@pytest.mark.parametrize(
    "overrides, words",
    [
        (dict(alpha=0.0), "alpha"),
        (dict(alpha=float("inf")), "alpha"),
        (dict(step_rule="newton"), "step_rule"),
        (dict(max_iterations=0), "max_iterations"),
        (dict(tolerance=0.0), "tolerance"),
        (dict(start="corner"), "start"),
    ],
)
def test_bad_parameters_name_the_parameter(overrides, words):
    with pytest.raises(ParameterError, match=words):
        make("jacobian-transpose", **overrides)
