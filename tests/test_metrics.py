"""Metrics and the temporal functional against hand computations and a known optimum."""

from __future__ import annotations

import numpy as np
import pytest

from workbench import Solution, evaluate, load_task
from workbench.measure.metrics import smoothness, temporal_cost
from workbench.model.constraints import TargetConstraint
from workbench.model.plants import LinearPlant
from workbench.model.task import Sequence, Smoothness, Task

OPTIMUM = [np.array([[1.0, 0.6, 0.0], [1.0, 0.4, 0.0]])]  # the paper's best toy solution


def toy(**smooth) -> Task:
    base = load_task("toy-linear")
    return Task(base.name, base.plant, base.sequences, smoothness=Smoothness(**smooth))


def test_toy_optimum_is_satisfied_with_the_papers_smoothness():
    metrics = evaluate(load_task("toy-linear"), Solution(x=OPTIMUM))
    assert metrics.status == "satisfied"
    assert metrics.max_error == pytest.approx(0.0, abs=1e-15)
    # x2 changes by 0.2 only: I = 1/2 * 0.2^2
    assert metrics.smoothness == pytest.approx(0.02)
    assert metrics.objective == pytest.approx(0.02)


def test_errors_are_masked_and_in_workspace_units():
    x = [np.array([[1.0, 0.5, 0.7], [0.0, 0.1, 0.2]])]  # c = (1.5, *) then (*, 0.3)
    metrics = evaluate(load_task("toy-linear"), Solution(x=x))
    assert metrics.status == "not_satisfied"
    assert metrics.max_error == pytest.approx(0.1)
    assert metrics.rms_error == pytest.approx(0.1)


def test_cyclic_smoothness_counts_the_closing_step():
    x = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 2.0]])
    plant = LinearPlant(np.eye(2))
    steps = tuple(TargetConstraint.build(row) for row in x)
    open_seq, closed = Sequence("a", steps, cyclic=False), Sequence("b", steps, cyclic=True)
    assert smoothness([x], (open_seq,)) == pytest.approx(0.5 * (1 + 4))
    assert smoothness([x], (closed,)) == pytest.approx(0.5 * (1 + 4 + 1 + 4))
    weighted = Task("w", plant, (closed,), smoothness=Smoothness(weight=[2.0, 0.0]))
    assert temporal_cost(weighted, [x]) == pytest.approx(0.5 * 2 * (1 + 0 + 1))
    masked = Task("m", plant, (closed,), smoothness=Smoothness(mask=[0, 1]))
    assert temporal_cost(masked, [x]) == pytest.approx(0.5 * (4 + 4))


def test_canonical_posture_term_and_joint_domain():
    task = toy(posture=np.array([1.0, 0.0, 0.0]), posture_weight=0.5)
    # gamma * sum |x_i - x0|^2 = 0.5 * (0.36 + 0.16)
    assert temporal_cost(task, OPTIMUM) == pytest.approx(0.02 + 0.5 * 0.52)
    arm = load_task("cyclic-square")
    joint = Task(arm.name, arm.plant, arm.sequences, smoothness=Smoothness(domain="joint"))
    x = [np.random.default_rng(1).uniform(-0.9, 0.9, (4, 6))]
    q = arm.plant.to_joint(x[0])
    np.testing.assert_allclose(q[:, 2:], np.arcsin(x[0][:, 2:]))
    expected = 0.5 * np.sum((q - np.roll(q, 1, axis=0)) ** 2)
    assert temporal_cost(joint, x) == pytest.approx(expected)
    assert evaluate(arm, Solution(x=x)).smoothness_joint == pytest.approx(expected)


def test_out_of_bounds_posture_is_the_methods_breach():
    x = [np.array([[1.1, 0.5, 0.0], [1.1, 0.4, 0.0]])]  # x1 = 1.1 > upper bound 1, meets c
    metrics = evaluate(load_task("toy-linear"), Solution(x=x))
    assert metrics.status == "failed"
    assert metrics.message == (
        "the method broke its contract: solution, sequence 'toy', step 0: unit 0 is 1.1, outside its bounds [0, 1]"
    )


@pytest.mark.parametrize(
    "x, words",
    [
        ([], "solution has 0 sequences"),
        ([np.zeros((3, 3))], "expected (2, 3)"),
        ([np.full((2, 3), np.nan)], "NaN or inf"),
    ],
)
def test_unusable_solutions_fail_with_a_reason(x, words):
    metrics = evaluate(load_task("toy-linear"), Solution(x=x))
    assert metrics.status == "failed" and words in metrics.message
    assert np.isnan(metrics.max_error)
