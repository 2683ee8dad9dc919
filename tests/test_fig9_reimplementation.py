"""Cross-checks of benchmarks/fig9_reimplementation.py's NumPy prototype (issue 28, item 4):
its eq. (13) gradient against finite differences of its own objective, its model's Jacobian
against finite differences, and its network, state units and smoothness term against the
workbench's, with the same weights."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from benchmarks.fig9_reimplementation import (
    Model,
    Net,
    Prototype,
    forced_states,
    new_net,
    objective_gradient,
    smoothness_gradient,
)
from methods.sequential_network.network import OutputMap, SequentialNet, StateDynamics
from workbench.model.standard_tasks import load_task
from workbench.model.temporal import temporal_descent

TARGETS = np.array([[0.5, -0.2], [0.5, 0.2], [0.1, 0.2], [0.1, -0.2]])


def _model(rng: np.random.Generator) -> Model:
    return Model(rng.uniform(-1, 1, (4, 6)), rng.uniform(-1, 1, 4), rng.uniform(-1, 1, (2, 4)), rng.uniform(-1, 1, 2))


def _objective(net: Net, states: np.ndarray, plant: Model, lam: float, closing: bool) -> float:
    """``J = E + lambda I`` at fixed ``lambda`` with the model standing in for the plant."""
    x = net.forward(states)[3]
    r = TARGETS - plant(x)
    d = np.diff(np.vstack([x, x[:1]]) if closing else x, axis=0)
    return 0.5 * np.sum(r * r) + lam * 0.5 * np.sum(d * d)


@pytest.mark.parametrize("closing", [True, False])
def test_eq13_gradient_matches_finite_differences(closing: bool) -> None:
    """With the plant replaced by the prototype's own model (so that the Jacobian sent back is the
    true one), eq. (13)'s gradient is that of ``E + lambda I`` with ``lambda = kappa E`` held."""
    rng = np.random.default_rng(3)
    proto = Prototype(closing=closing, beta=0.3)
    plant = _model(rng)
    net = new_net(rng, proto)
    net.b_h, net.b_x = rng.uniform(-0.3, 0.3, 4), rng.uniform(-0.3, 0.3, 6)
    states = forced_states(TARGETS, proto)
    x = net.forward(states)[3]
    grads, E, lam = objective_gradient(net, states, TARGETS, plant(x), plant.jacobian(x), proto)
    assert lam == pytest.approx(3 * E) and lam > 0.01
    step = 1e-6
    for name, g in grads.items():
        w = getattr(net, name)
        numeric = np.zeros_like(w)
        for index in np.ndindex(w.shape):
            keep = w[index]
            w[index] = keep + step
            up = _objective(net, states, plant, lam, closing)
            w[index] = keep - step
            down = _objective(net, states, plant, lam, closing)
            w[index] = keep
            numeric[index] = (up - down) / (2 * step)
        np.testing.assert_allclose(g, numeric, rtol=1e-5, atol=1e-8, err_msg=name)


def test_model_jacobian_matches_finite_differences() -> None:
    rng = np.random.default_rng(4)
    model = _model(rng)
    x = rng.uniform(-1, 1, (3, 6))
    numeric = np.stack([(model(x + 1e-6 * e) - model(x - 1e-6 * e)) / 2e-6 for e in np.eye(6)], axis=-1)  # (3, K, D)
    np.testing.assert_allclose(model.jacobian(x), numeric, rtol=1e-6, atol=1e-9)


def test_network_and_backprop_match_the_workbench_network() -> None:
    """The same weights in the project's ``SequentialNet``: the same postures, and the same weight
    gradient for the same articulatory errors (the project's descent is ``-dJ/dx``)."""
    rng = np.random.default_rng(5)
    proto = Prototype(radius=0.9, beta=0.05)
    net = new_net(rng, proto)
    net.b_h, net.b_x = rng.uniform(-0.3, 0.3, 4), rng.uniform(-0.3, 0.3, 6)
    states = forced_states(TARGETS, proto)
    q, h, a, x = net.forward(states)
    t = lambda v: torch.as_tensor(v)[None]  # noqa: E731
    dynamics = StateDynamics.from_phase(math.pi / 2, 0.9, 0.05, 2)
    theirs = SequentialNet(
        {
            "hidden.weight": t(net.W_h),
            "hidden.bias": t(net.b_h),
            "output.weight": t(net.W_x),
            "output.bias": t(net.b_x),
        },
        t(net.plan[None]),
        dynamics,
        OutputMap.for_bounds(-np.ones(6), np.ones(6)),
    )
    h2, a2, x2 = theirs.forward(theirs.plan_drive(theirs.plan(0)), t(states))
    np.testing.assert_allclose(x2[0].numpy(), x, rtol=1e-12, atol=1e-14)
    dJ_dx = rng.normal(size=x.shape)
    mine = net.backprop(q, h, a, dJ_dx)
    project = theirs.gradient(t(q), h2, a2, t(-dJ_dx), 0)
    names = {"W_h": "hidden.weight", "b_h": "hidden.bias", "W_x": "output.weight", "b_x": "output.bias"}
    for name, other in names.items():
        np.testing.assert_allclose(mine[name], project[other][0].numpy(), rtol=1e-10, atol=1e-14, err_msg=name)


@pytest.mark.parametrize("radius", [1.0, 0.9])
def test_state_units_match_the_workbench_dynamics(radius: float) -> None:
    proto = Prototype(radius=radius, beta=0.7)
    dynamics = StateDynamics.from_phase(2 * math.pi / 4, radius, 0.7, 2)
    s, theirs = dynamics.initial(1), []
    for y in torch.as_tensor(TARGETS):
        theirs.append(s[0].numpy())
        s = dynamics.step(s, y[None], None)
    np.testing.assert_allclose(forced_states(TARGETS, proto), np.array(theirs), atol=1e-14)


@pytest.mark.parametrize("closing", [True, False])
def test_smoothness_gradient_matches_the_workbench(closing: bool) -> None:
    task = load_task("cyclic-square")
    x = np.random.default_rng(6).uniform(-1, 1, (4, 6))
    np.testing.assert_allclose(smoothness_gradient(x, closing), -temporal_descent(task, x, closing), atol=1e-14)
