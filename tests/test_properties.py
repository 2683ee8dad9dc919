"""Property-based tests (hypothesis) of the constraint model and the kinematics backends."""

from __future__ import annotations

import numpy as np
import torch
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import robots
from workbench.model.constraints import ButtonConstraint, TargetConstraint

finite = st.floats(-2.0, 2.0, allow_nan=False)


@st.composite
def constraints_and_outputs(draw):
    k = draw(st.integers(1, 5))
    kinds = draw(st.lists(st.sampled_from(["eq", "le", "ge", "range", "free"]), min_size=k, max_size=k))
    target = np.array([draw(finite) for _ in range(k)])
    ends = np.sort(np.array([[draw(finite), draw(finite)] for _ in range(k)]), axis=1)
    constraint = TargetConstraint.build(target, kinds, ends[:, 0], ends[:, 1])
    y = np.array([draw(finite) for _ in range(k)])
    return constraint, target, ends, y


@settings(max_examples=300, deadline=None)
@given(constraints_and_outputs())
def test_H_and_the_masked_error_follow_eq_10(case):
    c, target, ends, y = case
    H, r = c.H(y), c.residual(y)
    assert set(np.unique(H)) <= {0.0, 1.0}
    for i, kind in enumerate(c.kinds):
        if kind == "eq":
            assert H[i] == 1 and r[i] == target[i] - y[i]
        elif kind == "free":
            assert H[i] == 0 and r[i] == 0
        elif kind == "le":
            assert (H[i] == 0) == (y[i] <= target[i]) and r[i] == min(0.0, target[i] - y[i])
        elif kind == "ge":
            assert (H[i] == 0) == (y[i] >= target[i]) and r[i] == max(0.0, target[i] - y[i])
        else:
            lo, hi = ends[i]
            inside = lo <= y[i] <= hi
            assert (H[i] == 0) == inside
            assert r[i] == (0.0 if inside else (lo - y[i] if y[i] < lo else hi - y[i]))
    # the masked error moves y to the nearest point of the constraint's box: it is then met
    assert np.all(c.residual(y + r) == 0) or np.allclose(c.residual(y + r), 0, atol=1e-12)
    assert abs(c.error(y) - np.linalg.norm(r)) <= 1e-12 * (1 + np.linalg.norm(r))


@settings(max_examples=200, deadline=None)
@given(arrays(float, 2, elements=finite), arrays(float, 4, elements=finite))
def test_a_button_is_assigned_to_the_nearer_endpoint(button, y):
    b = ButtonConstraint(button, ((0, 1), (2, 3)), 4)
    distances = [np.linalg.norm(y[:2] - button), np.linalg.norm(y[2:] - button)]
    assert abs(b.error(y) - min(distances)) <= 1e-12 * (1 + min(distances))
    assert b.H(y)[2 * b.assigned(y)] == 1 and b.H(y).sum() == 2


ROBOTS = {name: robots.load(name) for name in robots.available()}


@settings(max_examples=60, deadline=None)
@given(st.sampled_from(sorted(ROBOTS)), st.integers(0, 2**32 - 1))
def test_the_backends_agree_with_pinocchio(name, seed):
    robot = ROBOTS[name]
    x = np.random.default_rng(seed).uniform(-0.999, 0.999, (3, robot.dof))
    expected = robot.fk(x)
    np.testing.assert_allclose(robot.torch_fk(torch.from_numpy(x)).numpy(), expected, rtol=0, atol=1e-12)
    casadi = robot.casadi_fk()
    np.testing.assert_allclose(np.array(casadi.map(3)(x.T)).T, expected, rtol=0, atol=1e-12)
    h = 1e-7
    fd = np.stack([(robot.fk(x[0] + h * e) - robot.fk(x[0] - h * e)) / (2 * h) for e in np.eye(robot.dof)], axis=1)
    np.testing.assert_allclose(robot.jacobian(x[0]), fd, rtol=1e-5, atol=1e-5)
