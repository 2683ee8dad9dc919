"""Task construction validates every field; every kind of plant works with a method."""

from __future__ import annotations

import numpy as np
import pytest

import robots
from workbench import Solution, evaluate, load_task, make, run
from workbench.errors import PlantError, TaskError
from workbench.measure.residuals import step_residual
from workbench.model.constraints import TargetConstraint
from workbench.model.functions import Components, LinearMap, SquaredDistance
from workbench.model.plants import FunctionPlant, LinearPlant, Plant
from workbench.model.task import ArticulatoryConstraint, Criterion, Sequence, Smoothness, Task


def seq(*targets, name="s", cyclic=False):
    return Sequence(name, tuple(TargetConstraint.build(t) for t in targets), cyclic)


PLANT = LinearPlant(np.eye(2), -1, 1)


@pytest.mark.parametrize(
    "kwargs, words",
    [
        (dict(sequences=()), "sequences is empty"),
        (dict(sequences=(Sequence("e", ()),)), r"sequences\[0\] \('e'\) has no steps"),
        (dict(sequences=(seq([0.1, 0.2, 0.3]),)), r"sequences\[0\].steps\[0\] has 3 components; plant 'linear' has 2"),
        (dict(sequences=(seq([0.1, 0.2]), seq([0.1, 0.2]))), "sequence names must be unique"),
        (dict(tolerance=0.0), "tolerance must be a positive number"),
        (dict(tolerance=float("nan")), "tolerance must be a positive number"),
        (dict(gain=np.array([[1.0, 2.0], [2.0, 1.0]])), "symmetric positive definite"),
        (dict(gain=np.eye(3)), r"gain must have shape \(2, 2\)"),
        (dict(smoothness=Smoothness(posture_weight=1.0)), "posture is missing"),
        (dict(smoothness=Smoothness(weight=np.ones(3))), "smoothness.weight"),
        (dict(smoothness=Smoothness(mask=np.array([1, 0.5]))), "mask entries must be 0 or 1"),
        (dict(smoothness=Smoothness(domain="target")), "smoothness.domain"),
        (
            dict(constraints=(ArticulatoryConstraint(Components([4]), TargetConstraint.build([0.0])),)),
            r"constraints\[0\]: unit index 4 out of range",
        ),
        (dict(criteria=(Criterion(LinearMap(np.eye(2))),)), r"criteria\[0\] must be a scalar"),
        (dict(plant="manipulator-1"), "plant must be a plant object"),
    ],
)
def test_invalid_tasks_name_the_field(kwargs, words):
    fields = dict(name="t", plant=PLANT, sequences=(seq([0.1, 0.2]),))
    fields.update(kwargs)
    with pytest.raises(TaskError, match=words):
        Task(**fields)


def test_plants_validate_their_inputs():
    with pytest.raises(PlantError, match="plant.lower must not exceed plant.upper"):
        LinearPlant(np.eye(2), 1, -1)
    with pytest.raises(PlantError, match=r"x must have shape \(2,\) or \(N, 2\)"):
        PLANT.fk(np.zeros(3))
    with pytest.raises(PlantError, match="contains NaN"):
        PLANT.fk(np.array([np.nan, 0.0]))
    with pytest.raises(PlantError, match="has no CasADi form"):
        FunctionPlant(np.sin, np.cos, 1, 1).casadi_fk()


def test_every_plant_kind_satisfies_the_protocol_and_backends_agree():
    arm = robots.load("manipulator-1")
    function = FunctionPlant(arm.fk, arm.jacobian, 6, 2, -1, 1, torch_fk=arm.torch_fk, casadi_fk=arm.casadi_fk())
    for plant in (arm, PLANT, function):
        assert isinstance(plant, Plant)
    x = np.random.default_rng(0).uniform(-0.9, 0.9, (5, 6))
    np.testing.assert_allclose(function.fk(x), arm.fk(x))
    np.testing.assert_allclose(np.asarray(function.casadi_fk()(x[0])).ravel(), arm.fk(x[0]), atol=1e-12)
    import torch

    np.testing.assert_allclose(PLANT.torch_fk(torch.tensor(x[:, :2])).numpy(), x[:, :2])


def test_a_function_plant_is_solved_like_the_robot_it_wraps():
    arm = robots.load("manipulator-1")
    base = load_task("cyclic-square")
    plant = FunctionPlant(arm.fk, arm.jacobian, 6, 2, -1, 1, name="wrapped")
    task = Task("wrapped", plant, base.sequences)
    a, b = run(make("pseudoinverse"), task, 0), run(make("pseudoinverse"), base, 0)
    assert a.metrics.status == "satisfied"
    np.testing.assert_allclose(a.solution.x[0], b.solution.x[0], atol=1e-12)


def test_constraints_on_x_are_hard_and_criteria_soft():
    base = load_task("line-a")
    elbow_up = ArticulatoryConstraint(Components([2, 3]), TargetConstraint.build([0.2, 0.2], kinds=["ge", "ge"]))
    norm = Criterion(SquaredDistance())
    task = Task("c", base.plant, base.sequences, constraints=(elbow_up,), criteria=(norm,))
    result = run(make("pseudoinverse"), task, 0)
    assert result.metrics.status == "satisfied", result.metrics
    assert np.all(result.solution.x[0][:, 2:4] >= 0.2 - 1e-9)
    # the hard constraint counts in the error: a posture below 0.2 is not satisfied
    x = result.solution.x[0].copy()
    rows = step_residual(task, task.sequences[0].steps[0], x[0] * np.array([1, 1, 0, 0, 1, 1]))
    assert rows.error > 0.1
    # the criterion's cost enters the objective at its initial gain
    assert result.metrics.objective == pytest.approx(result.metrics.smoothness + norm.cost(result.solution.x[0]))


def test_evaluate_on_a_solution_from_elsewhere():
    task = load_task("planar-2link-arc")
    arm = task.plant
    # closed-form inverse kinematics of the 2-link arm, elbow branch theta_2 in [0, pi/2]
    points = np.array([s.target for s in task.sequences[0].steps])
    r2 = np.sum(points**2, axis=1)
    theta2 = np.arccos((r2 - 0.5**2 - 0.4**2) / (2 * 0.5 * 0.4))
    theta1 = np.arctan2(points[:, 1], points[:, 0]) - np.arctan2(0.4 * np.sin(theta2), 0.5 + 0.4 * np.cos(theta2))
    x = np.column_stack([np.sin(theta1), theta2 / (np.pi / 4) - 1])
    np.testing.assert_allclose(arm.to_joint(x), np.column_stack([theta1, theta2]), atol=1e-12)
    metrics = evaluate(task, Solution(x=[x]))
    assert metrics.status == "satisfied" and metrics.max_error < 1e-12
    # and the pseudoinverse finds that unique solution
    found = run(make("pseudoinverse"), task, 0).solution.x[0]
    np.testing.assert_allclose(found, x, atol=1e-8)


def test_step_residual_rows_and_jacobian_against_finite_differences():
    task = load_task("two-arm")
    step = task.sequences[0].steps[0]
    x = np.random.default_rng(5).uniform(-0.8, 0.8, 6)
    rows = step_residual(task, step, x)
    assert rows.residual.shape == (2,) and rows.jacobian.shape == (2, 6)  # the free arm dropped
    assert rows.error == pytest.approx(step.error(task.plant.fk(x)))
    from workbench.measure.residuals import step_error

    assert step_error(task, step, x) == pytest.approx(rows.error)
    # residual = y* - c(x) on the assigned endpoint's rows, so d residual / dx = -J on those rows
    h = 1e-6
    fd = np.column_stack(
        [
            (step.residual(task.plant.fk(x + h * e)) - step.residual(task.plant.fk(x - h * e))) / (2 * h)
            for e in np.eye(6)
        ]
    )
    active = step.H(task.plant.fk(x)) > 0
    np.testing.assert_allclose(-fd[active], rows.jacobian, atol=1e-7)
