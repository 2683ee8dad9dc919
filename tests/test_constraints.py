"""The configurational constraint model against hand computations (eq. 10)."""

from __future__ import annotations

import numpy as np
import pytest

from workbench.errors import TaskError
from workbench.model.constraints import ButtonConstraint, TargetConstraint
from workbench.model.task import GainSchedule

NAN = np.nan


def test_eq_H_is_one_and_residual_is_target_minus_output():
    c = TargetConstraint.build([0.5, -0.2])
    y = np.array([0.4, 0.1])
    assert c.kinds == ("eq", "eq")
    np.testing.assert_array_equal(c.H(y), [1, 1])
    np.testing.assert_allclose(c.residual(y), [0.1, -0.3])
    assert c.error(y) == pytest.approx(np.hypot(0.1, 0.3))


def test_free_component_has_zero_H_and_no_error():
    c = TargetConstraint.build([NAN, 0.4])
    y = np.array([123.0, 0.1])
    assert c.kinds == ("free", "eq")
    np.testing.assert_array_equal(c.H(y), [0, 1])
    np.testing.assert_allclose(c.residual(y), [0.0, 0.3])


@pytest.mark.parametrize(
    "kind, y, H, residual",
    [
        ("le", 0.3, 0, 0.0),  # met: x_j <= 0.4 -> no error
        ("le", 0.5, 1, -0.1),  # violated: error 0.4 - x_j as if 0.4 were the target
        ("ge", 0.5, 0, 0.0),
        ("ge", 0.3, 1, 0.1),
        ("le", 0.4, 0, 0.0),  # on the boundary: met
    ],
)
def test_inequalities_follow_the_paper(kind, y, H, residual):
    c = TargetConstraint.build([0.4], kinds=[kind])
    assert c.H(np.array([y]))[0] == H
    assert c.residual(np.array([y]))[0] == pytest.approx(residual)


@pytest.mark.parametrize("y, H, residual", [(0.0, 0, 0.0), (-0.5, 1, 0.3), (0.7, 1, -0.2)])
def test_range_is_the_pair_of_inequalities(y, H, residual):
    c = TargetConstraint.build([NAN], kinds=["range"], lower=[-0.2], upper=[0.5])
    assert c.H(np.array([y]))[0] == H
    assert c.residual(np.array([y]))[0] == pytest.approx(residual)
    # the same as summing the errors of the two inequalities it stands for
    le = TargetConstraint.build([0.5], kinds=["le"]).residual(np.array([y]))[0]
    ge = TargetConstraint.build([-0.2], kinds=["ge"]).residual(np.array([y]))[0]
    assert c.residual(np.array([y]))[0] == pytest.approx(le + ge)


def test_batched_H_matches_rowwise():
    c = TargetConstraint.build([0.1, NAN, 0.3], kinds=["eq", "free", "le"])
    ys = np.random.default_rng(0).uniform(-1, 1, (20, 3))
    np.testing.assert_array_equal(c.H(ys), np.stack([c.H(y) for y in ys]))


def test_button_goes_to_the_nearer_endpoint():
    b = ButtonConstraint(np.array([0.35, 0.15]), ((0, 1), (2, 3)), 4)
    y = np.array([0.3, 0.1, -0.3, 0.1])  # endpoint A is nearer
    assert b.assigned(y) == 0
    np.testing.assert_array_equal(b.H(y), [1, 1, 0, 0])
    assert b.error(y) == pytest.approx(np.hypot(0.05, 0.05))
    y2 = np.array([-0.3, 0.1, 0.34, 0.15])  # now B is nearer
    assert b.assigned(y2) == 1
    np.testing.assert_array_equal(b.H(y2), [0, 0, 1, 1])
    assert b.error(y2) == pytest.approx(0.01)


@pytest.mark.parametrize(
    "kwargs, words",
    [
        (dict(target=[0.1], kinds=["between"]), "unknown kind 'between'"),
        (dict(target=[NAN], kinds=["range"], lower=[0.5], upper=[0.1]), "inverted range"),
        (dict(target=[NAN], kinds=["eq"]), "needs a numeric target"),
        (dict(target=[NAN], kinds=["range"]), "needs numeric lower and upper"),
        (dict(target=[0.1, 0.2], kinds=["eq"]), "1 kinds for 2 components"),
        (dict(target=[np.inf]), "contains inf"),
        (dict(target=[]), "is empty"),
        (dict(target=[["a"]]), "must be numeric"),
    ],
)
def test_bad_constraints_name_the_problem(kwargs, words):
    with pytest.raises(TaskError, match=words):
        TargetConstraint.build(field="steps[3]", **kwargs)


def test_gain_schedules_anneal_to_zero():
    assert GainSchedule(2.0, "linear", 10)(5) == pytest.approx(1.0)
    assert GainSchedule(2.0, "linear", 10)(20) == 0.0
    assert GainSchedule(2.0, "exponential", 10)(10) == pytest.approx(1.0)
    assert GainSchedule(2.0, "constant", 10)(1000) == 2.0
    with pytest.raises(TaskError, match="horizon"):
        GainSchedule(1.0, "linear", 0)
