"""Eq. (13)'s terms one by one, and the learner's phase table.

The whole update is checked against autograd and finite differences of eq. (12) in
``test_sequential_network_gradient.py``; here each term is checked on its own against an
independent computation: the temporal descent against finite differences of the temporal value
(:mod:`workbench.model.temporal`, the one home the metrics also use), eq. (13) itself against the
derivative of eq. (12) written out step by step, the weighted error and the extensions against
hand computations or finite differences of the functional they descend.
"""

from __future__ import annotations

import numpy as np
import pytest
import torch

import robots
from methods.sequential_network.eq13 import (
    Objective,
    criteria_descent,
    eq13,
    hard_constraint_descent,
    sent_through_jacobian,
    shifted_error,
)
from methods.sequential_network.params import SequentialNetworkParams
from methods.sequential_network.training import Phase, Training
from workbench.model.constraints import TargetConstraint
from workbench.model.functions import Components, SquaredDistance
from workbench.model.plants import LinearPlant
from workbench.model.task import ArticulatoryConstraint, Criterion, GainSchedule, Sequence, Smoothness, Task
from workbench.model.temporal import temporal_descent, temporal_value


def _task(plant, smoothness: Smoothness = Smoothness(), **extra) -> Task:
    """Plant ``plant`` on one cyclic sequence of four steps (targets 0), with ``extra`` fields."""
    steps = tuple(TargetConstraint.build(np.zeros(plant.target_dim)) for _ in range(4))
    return Task("t", plant, (Sequence("s", steps, cyclic=True),), smoothness=smoothness, **extra)


SMOOTHNESS = {
    "identity": Smoothness(),
    "weighted-masked": Smoothness(weight=np.array([[2.0, 0.3, 0.0], [0.1, 1.0, 0.0], [0.0, 0.0, 0.5]]), mask=[1, 1, 0]),
    "posture": Smoothness(posture=np.array([0.1, -0.2, 0.3]), posture_weight=0.4),
}


def _numeric_gradient(f, x: np.ndarray, h: float = 1e-6) -> np.ndarray:
    grad = np.zeros_like(x)
    for index in np.ndindex(x.shape):
        up, down = x.copy(), x.copy()
        up[index] += h
        down[index] -= h
        grad[index] = (f(up) - f(down)) / (2 * h)
    return grad


@pytest.mark.parametrize("cyclic", [False, True])
@pytest.mark.parametrize("name", list(SMOOTHNESS))
def test_temporal_descent_is_minus_the_gradient_of_the_temporal_value(name, cyclic):
    task = _task(LinearPlant(np.eye(3)), SMOOTHNESS[name])
    x = np.random.default_rng(0).uniform(-1, 1, (2, 4, 3))  # two stacked performances
    numeric = _numeric_gradient(lambda z: temporal_value(task, z, cyclic).sum(), x)
    np.testing.assert_allclose(temporal_descent(task, x, cyclic), -numeric, atol=1e-8)


def test_temporal_descent_in_the_joint_domain_follows_the_articulation():
    arm = robots.load("manipulator-1")
    task = _task(arm, Smoothness(domain="joint"))
    x = np.random.default_rng(1).uniform(-0.9, 0.9, (1, 4, arm.dof))
    numeric = _numeric_gradient(lambda z: temporal_value(task, z, True).sum(), x)
    np.testing.assert_allclose(temporal_descent(task, x, True), -numeric, atol=1e-7)


def test_eq13_is_the_derivative_of_eq12_step_by_step():
    """``delta x_i = J^T Gamma H e_i - lambda L (x_i - x_{i-1}) + lambda L (x_{i+1} - x_i)``, the
    terms that do not exist at the ends dropped, written out with a diagonal ``Lambda G``."""
    rng = np.random.default_rng(2)
    L = np.array([2.0, 0.0, 0.5])  # Lambda G, diagonal
    task = _task(LinearPlant(np.eye(3)), Smoothness(weight=L))
    x, configurational, lam = rng.normal(size=(1, 4, 3)), rng.normal(size=(1, 4, 3)), np.array([0.7])
    temporal = torch.from_numpy(temporal_descent(task, x, cyclic=False))
    got = eq13(torch.from_numpy(configurational), lam, temporal).numpy()[0]
    for i in range(4):
        expected = configurational[0, i].copy()
        if i > 0:
            expected -= lam[0] * L * (x[0, i] - x[0, i - 1])
        if i < 3:
            expected += lam[0] * L * (x[0, i + 1] - x[0, i])
        np.testing.assert_allclose(got[i], expected, rtol=1e-14, atol=1e-14)


def test_the_weighted_error_is_h_gamma_h_so_a_dont_care_receives_none():
    """With a full ``Gamma`` the error is weighted ``H Gamma H (y* - c)``: the free row gets
    nothing through ``Gamma``'s off-diagonal entry (``Gamma H (y* - c)`` would give it 0.05)."""
    task = _task(LinearPlant(np.eye(2)), gain=np.array([[2.0, 0.5], [0.5, 1.0]]))
    objective = Objective.of(task, closing_step=False)
    residual = torch.tensor([[[0.1, 0.0]]], dtype=torch.float64)  # H (y* - c), the second row free
    H = torch.tensor([[[1.0, 0.0]]], dtype=torch.float64)
    np.testing.assert_array_equal(objective.weighted(residual, H).numpy(), [[[0.1 * 2.0, 0.0]]])
    np.testing.assert_array_equal(objective.weighted(residual, None).numpy(), [[[0.1 * 2.0, 0.1 * 0.5]]])


def test_shifted_error_moves_only_the_rows_in_force():
    residual = torch.tensor([[[0.1, 0.0]]], dtype=torch.float64)  # H (y* - c); the second row free
    H = torch.tensor([[[1.0, 0.0]]], dtype=torch.float64)
    shifted = shifted_error(residual, H, np.array([[[0.25, 3.0]]]))
    np.testing.assert_array_equal(shifted.numpy(), [[[0.1 + 0.25, 0.0]]])


def test_plant_rows_send_the_error_through_the_plants_jacobian():
    arm = robots.load("manipulator-1")
    x = torch.as_tensor(np.random.default_rng(3).uniform(-0.9, 0.9, (2, 3, arm.dof)))
    sent = torch.as_tensor(np.random.default_rng(4).normal(size=(2, 3, 2)))

    class Model:  # a forward model whose Jacobian is zero: only plant rows receive anything
        @staticmethod
        def vjp(x, v):
            return torch.zeros_like(x)

    got = sent_through_jacobian(Model(), _task(arm), x, sent, np.array([False, True])).numpy()
    np.testing.assert_array_equal(got[0], 0.0)
    for i in range(3):
        np.testing.assert_allclose(got[1, i], arm.jacobian(x[1, i].numpy()).T @ sent[1, i].numpy(), rtol=1e-12)


def test_hard_constraint_and_criterion_descents_against_finite_differences():
    plant = LinearPlant(np.eye(3))
    hard = ArticulatoryConstraint(Components([0, 2]), TargetConstraint.build([0.3, -0.1], kinds=["ge", "le"]))
    criterion = Criterion(SquaredDistance(), 0.0, GainSchedule(0.3, "linear", 10))
    task = _task(plant, constraints=(hard,), criteria=(criterion,))
    x = np.random.default_rng(5).uniform(-1, 1, (1, 4, 3))

    def hard_value(z):
        r = hard.constraint.residual(hard.function.value(z.reshape(-1, 3)))
        return 0.5 * np.sum(r**2)

    def criterion_value(z):
        return criterion.gain(2) * criterion.cost(z.reshape(-1, 3))

    descent, squared = hard_constraint_descent(task, torch.as_tensor(x))
    np.testing.assert_allclose(descent.numpy(), -_numeric_gradient(hard_value, x), atol=1e-8)
    assert squared.sum() == pytest.approx(2 * hard_value(x))
    np.testing.assert_allclose(
        criteria_descent(task, torch.as_tensor(x), 2).numpy(), -_numeric_gradient(criterion_value, x), atol=1e-8
    )


def _advanced(
    phase: Phase, error: float, params: SequentialNetworkParams, t: int = 5, refined: int = 0, stalled: bool = False
) -> Phase:
    state = Training.start(1, [4], 2, params.trials + params.refine_trials)
    state.phase[0], state.errors[0], state.refined[0] = phase, error, refined
    state.best[0] = error if stalled else np.inf  # no progress this time
    state.last_progress[0] = t - params.patience if stalled else t
    state.advance(t, stop_error=0.01, params=params)
    return Phase(state.phase[0])


def test_the_phase_table():
    paper = SequentialNetworkParams(trials=100)
    refined = SequentialNetworkParams(trials=100, refine_trials=10)
    assert _advanced(Phase.LEARN, 0.5, paper) is Phase.LEARN
    assert _advanced(Phase.LEARN, 0.001, paper) is Phase.DONE  # met, no refinement
    assert _advanced(Phase.LEARN, 0.001, refined) is Phase.REFINE
    assert _advanced(Phase.LEARN, 0.001, refined, t=99) is Phase.REFINE  # met as the trials run out
    assert _advanced(Phase.LEARN, 0.5, paper, t=99) is Phase.DONE  # trials spent
    assert _advanced(Phase.LEARN, 0.5, paper, stalled=True) is Phase.DONE
    assert _advanced(Phase.REFINE, 0.001, refined, refined=9) is Phase.REFINE
    assert _advanced(Phase.REFINE, 0.001, refined, refined=10) is Phase.SETTLE
    assert _advanced(Phase.REFINE, 0.5, refined, refined=10) is Phase.SETTLE  # not met: nothing else moves it
    assert _advanced(Phase.REFINE, 0.5, refined, refined=3, stalled=True) is Phase.REFINE
    assert _advanced(Phase.SETTLE, 0.5, refined) is Phase.SETTLE
    assert _advanced(Phase.SETTLE, 0.5, refined, t=99) is Phase.SETTLE  # the learning trials' budget is not its
    assert _advanced(Phase.SETTLE, 0.5, refined, stalled=True) is Phase.SETTLE
    assert _advanced(Phase.SETTLE, 0.001, refined) is Phase.DONE
    assert _advanced(Phase.DONE, 0.5, paper) is Phase.DONE


def test_refinement_starts_after_the_trial_that_met_the_condition_and_holds_the_lambda_floor():
    params = SequentialNetworkParams(trials=100, refine_trials=10, lambda_gain=3.0, lambda_floor=0.1)
    state = Training.start(2, [4], 2, params.trials + params.refine_trials)
    state.errors[:] = [[0.001], [0.5]]
    state.advance(7, 0.01, params)
    assert list(state.phase) == [Phase.REFINE, Phase.LEARN] and list(state.refine_start) == [8, -1]
    lam = state.smoothness_weight(8, np.array([0.001, 0.001]), params)  # kappa E = 0.003 for both
    np.testing.assert_array_equal(lam, [0.1, 3.0 * 0.001])
    np.testing.assert_array_equal(state.lambdas[8], lam)
    assert state.info()["refine_start"] == [8, None]


def test_the_multipliers_integrate_the_refining_networks_error():
    params = SequentialNetworkParams(refine_trials=10, multiplier_rate=0.5)
    state = Training.start(2, [1], 1, params.trials + params.refine_trials)
    assert state.step_multipliers(0, np.ones((2, 1, 1)), params) is None  # nobody refining
    state.phase[0] = Phase.REFINE
    residual = np.full((2, 1, 1), 0.2)
    for expected in (0.0, 0.1, 0.2):  # mu before each trial, then mu += 0.5 * 0.2
        shift = state.step_multipliers(0, residual, params)
        np.testing.assert_allclose(shift[:, 0, 0], [expected, 0.0])
    assert list(state.refined) == [3, 0]


def test_a_stalled_network_stops_learning():
    params = SequentialNetworkParams(trials=1000, patience=50)
    state = Training.start(1, [4], 2, params.trials)
    state.errors[0] = 0.5
    state.advance(0, 0.01, params)  # the first error is progress
    state.advance(49, 0.01, params)
    assert state.phase[0] == Phase.LEARN
    state.advance(50, 0.01, params)
    assert state.phase[0] == Phase.DONE
