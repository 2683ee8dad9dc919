"""The learner's forward model beyond the paper (issue 27): identification checked against the
plant and re-identified, the model learned on the learner's own experience (values, derivative
matching), the plant evaluations counted, and every option batched equal to one by one."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from methods.sequential_network import functional
from methods.sequential_network.forward_model import articulatory_box, identify, sample_articulatory
from methods.sequential_network.model_check import CHECK_POSTURES, Stream, held_out, model_fit, stream
from methods.sequential_network.online import OnlineModel, Ring
from methods.sequential_network.params import SequentialNetworkParams
from workbench import load_task, make
from workbench.errors import ParameterError

EVERYTHING = dict(
    model_trials=100,
    model_batch=5,
    model_optimizer="adam",
    model_rate=0.01,
    model_span=0.5,
    model_retries=2,
    model_fit_limit=1e-6,  # every first model fails the check: re-identification runs
    model_refit="both",
    refit_every=2,
    refit_steps=2,
    replay_size=40,
    probes=2,
    trials=30,
    refine_trials=10,
    lambda_floor=0.1,
    multiplier_rate=0.02,
    stop_error=30.0,
)
"""Every option of the issue on, at small budgets."""


def _model(plant, seeds=(0,), hidden=8):
    return identify(plant, [torch.Generator().manual_seed(s) for s in seeds], hidden, 200, 10, 0.01, 0.9, 0.5, "adam")


def test_the_models_directional_derivative_is_its_jacobian_times_the_direction_as_autograd_has_it():
    plant = load_task("ur5-square").plant
    model = _model(plant, (0, 1)).model
    g = torch.Generator().manual_seed(3)
    x = 0.5 * (2 * torch.rand(2, 5, plant.dof, generator=g, dtype=torch.float64) - 1)
    delta = torch.randn(2, 5, plant.dof, generator=g, dtype=torch.float64)
    by_jacobian = (model.jacobian(x) @ delta[..., None])[..., 0]
    _, by_autograd = torch.autograd.functional.jvp(model, (x,), (delta,))
    torch.testing.assert_close(model.jvp(x, delta), by_jacobian, rtol=1e-12, atol=1e-14)
    torch.testing.assert_close(model.jvp(x, delta), by_autograd, rtol=1e-12, atol=1e-14)


def test_packed_models_are_views_of_one_tensor_with_the_same_outputs():
    model = _model(load_task("cyclic-square").plant, (0, 1)).model
    packed, flat = model.packed()
    x = torch.zeros(2, 3, 6, dtype=torch.float64)
    torch.testing.assert_close(packed(x), model(x), rtol=0, atol=0)
    flat.mul_(0)
    assert torch.all(packed.V_h == 0) and not torch.all(model.V_h == 0)


def test_the_identification_box_shrinks_about_the_centre_and_span_one_is_the_papers_sample():
    plant = load_task("ur5-square").plant
    lower, upper = articulatory_box(plant, 0.25)
    np.testing.assert_allclose(lower, -0.25)
    np.testing.assert_allclose(upper, 0.25)
    full = sample_articulatory(plant, torch.Generator().manual_seed(0), 50)
    unit = torch.rand(50, plant.dof, generator=torch.Generator().manual_seed(0), dtype=torch.float64)
    torch.testing.assert_close(full, -1 + 2 * unit, rtol=0, atol=0)
    small = sample_articulatory(plant, torch.Generator().manual_seed(0), 50, 0.25)
    torch.testing.assert_close(small, 0.25 * full, rtol=0, atol=1e-15)


def test_model_fit_is_the_rms_value_error_and_the_relative_frobenius_jacobian_error():
    plant = load_task("cyclic-square").plant
    model = _model(plant).model
    x = held_out(plant, [0])
    fit = model_fit(model, plant, x, jacobians=10)
    y = np.array([plant.fk(row) for row in x[0].numpy()])
    y_model = model(x)[0].detach().numpy()
    assert fit.value_rms[0] == pytest.approx(np.sqrt(np.mean(np.sum((y_model - y) ** 2, 1))), rel=1e-12)
    assert fit.spread[0] == pytest.approx(np.sqrt(np.mean(np.sum((y - y.mean(0)) ** 2, 1))), rel=1e-12)
    # the model's Jacobian by central differences of the model, the plant's by Pinocchio
    h, squared, total = 1e-6, 0.0, 0.0
    for row in x[0, :10].numpy():
        columns = []
        for k in range(plant.dof):
            step = np.zeros(plant.dof)
            step[k] = h
            ahead, behind = (model(torch.as_tensor(row + s)[None, None])[0, 0].detach().numpy() for s in (step, -step))
            columns.append((ahead - behind) / (2 * h))
        J_model, J = np.stack(columns, 1), plant.jacobian(row)
        squared, total = squared + np.sum((J_model - J) ** 2), total + np.sum(J**2)
    assert fit.jacobian_error[0] == pytest.approx(np.sqrt(squared / total), rel=1e-6)
    assert x.shape == (1, CHECK_POSTURES, plant.dof)


def test_held_out_postures_come_from_their_own_stream_the_same_whatever_the_batch():
    plant = load_task("cyclic-square").plant
    both = held_out(plant, [3, 4])
    torch.testing.assert_close(both[1], held_out(plant, [4])[0], rtol=0, atol=0)
    assert not torch.equal(both[0], both[1])
    first = torch.rand(3, generator=stream(3, Stream.CHECK), dtype=torch.float64)
    assert not torch.equal(first, torch.rand(3, generator=stream(3, Stream.PROBES), dtype=torch.float64))
    assert not torch.equal(first, torch.rand(3, generator=torch.Generator().manual_seed(3), dtype=torch.float64))


@pytest.mark.parametrize("limit, attempts", [(1e-6, 3), (10.0, 1)])
def test_a_model_that_fails_its_check_is_identified_again_up_to_the_retries(limit, attempts):
    task = load_task("cyclic-square")
    params = dict(model_trials=50, model_batch=4, trials=3, model_retries=2, model_fit_limit=limit)
    solution = make("sequential-network", **params).solve(task, 0)
    assert solution.info["model_attempts"] == attempts
    assert solution.info["model_evaluations"] == attempts * 50 * 4
    assert solution.info["check_evaluations"] == attempts * CHECK_POSTURES


def test_the_ring_keeps_the_newest_rows_per_network():
    ring = Ring.empty(2, 4, (1,))
    for start in (0, 3):
        values = torch.arange(start, start + 3, dtype=torch.float64).reshape(1, 3, 1)
        ring.push(np.array([1]), [values])
    assert ring.columns[0][1, :, 0].tolist() == [4.0, 5.0, 2.0, 3.0] and ring.filled[1].tolist() == [1.0] * 4
    assert ring.filled[0].sum() == 0 and ring.position.tolist() == [0, 6]
    ring.push(np.array([0]), [torch.arange(6, dtype=torch.float64).reshape(1, 6, 1)])
    assert sorted(ring.columns[0][0, :, 0].tolist()) == [2.0, 3.0, 4.0, 5.0]  # the newest 4 of 6


@pytest.mark.parametrize("refit", ["values", "derivatives", "both"])
def test_refits_fit_the_buffer_and_derivative_matching_brings_the_jacobian_to_the_plants(refit):
    task = load_task("ur5-square")
    plant, seeds = task.plant, [0, 1]
    params = SequentialNetworkParams(model_refit=refit, probes=4, probe_scale=0.02, refit_steps=200, refit_rate=0.1)
    online = OnlineModel(_model(plant, seeds, hidden=16).model, plant, params, seeds)
    g = torch.Generator().manual_seed(5)
    x = 0.3 * (2 * torch.rand(2, 8, plant.dof, generator=g, dtype=torch.float64) - 1)
    y = plant.fk(x.reshape(-1, plant.dof).numpy()).reshape(2, 8, -1)
    online.observe(x, y, np.array([True, True]))
    assert online.evaluations.tolist() == [32, 32]  # 8 postures x 4 probes, each network
    before = model_fit(online.model, plant, x, jacobians=8)
    loss_before = online.loss(online.model).detach()
    online.refit(np.array([True, False]))
    after = model_fit(online.model, plant, x, jacobians=8)
    assert online.loss(online.model)[0] < 0.5 * loss_before[0]
    assert online.refits.tolist() == [1, 0]
    assert after.value_rms[1] == before.value_rms[1]  # an inactive network's model stays as it was
    if refit == "derivatives":  # slower: 1.01 -> 0.76 here, where eq. 9 on the values leaves it at 0.96
        assert after.jacobian_error[0] < 0.85 * before.jacobian_error[0]
    else:
        assert after.value_rms[0] < 0.5 * before.value_rms[0]


def _bits(t: torch.Tensor) -> list[int]:
    return t.contiguous().view(torch.int64).flatten().tolist()


def test_the_logistic_layers_backward_gives_autograds_bits():
    """The layer's one autograd node sends back what autograd of its four operations sends back,
    to the bit (a loss through two layers, as the forward model's, every argument differentiated)."""
    g = torch.Generator().manual_seed(3)

    def rand(*shape: int) -> torch.Tensor:
        return (2 * torch.rand(shape, generator=g, dtype=torch.float64) - 1).requires_grad_(True)

    bias, inputs, weights, bias_2, weights_2 = (
        rand(3, 1, 8),
        rand(3, 50, 4),
        rand(3, 4, 8),
        rand(3, 1, 2),
        rand(3, 8, 2),
    )
    target = torch.rand(3, 50, 2, generator=g, dtype=torch.float64)

    def gradients(layer) -> list[torch.Tensor]:
        out = layer(bias_2, layer(bias, inputs, weights), weights_2)
        return torch.autograd.grad((out - target).pow(2).sum(), (bias, inputs, weights, bias_2, weights_2))

    composite = gradients(lambda b, x, w: functional._logistic(b, x, w)[0])
    for ours, theirs in zip(gradients(functional.logistic_layer), composite):
        assert _bits(ours) == _bits(theirs)


def test_a_refit_of_some_networks_equals_the_whole_batchs_to_the_bit():
    """Refitting only the active networks' models gives them the weights and Adam state a refit
    computed for the whole batch (then masked) gives them; the others stay as they were."""
    task = load_task("four-squares")
    plant, seeds = task.plant, [0, 1, 2]
    params = SequentialNetworkParams(model_refit="both", probes=2, replay_size=24, refit_steps=2, refit_rate=0.01)
    subset, whole = (OnlineModel(_model(plant, seeds).model, plant, params, seeds) for _ in range(2))
    rng = np.random.default_rng(0)
    g = torch.Generator().manual_seed(1)
    lower, upper = torch.tensor(plant.lower), torch.tensor(plant.upper)  # copies of the read-only bounds
    for _ in range(12):
        active = rng.random(3) < 0.6
        x = lower + (upper - lower) * torch.rand(3, 4, plant.dof, generator=g, dtype=torch.float64)
        y = plant.fk(x.reshape(-1, plant.dof).numpy()).reshape(3, 4, -1)
        for online in (subset, whole):
            online.observe(x, y, active)
        subset.refit(active)
        for _ in range(params.refit_steps):  # the whole batch's gradient, masked by Adam
            leaf = whole.flat.detach().clone().requires_grad_(True)
            (gradient,) = torch.autograd.grad(whole.loss(whole.model.packed(leaf)[0]).sum(), leaf)
            whole._adam.step(whole.flat, gradient, active)
        assert _bits(subset.flat) == _bits(whole.flat)
        assert _bits(subset._adam.first) == _bits(whole._adam.first)
        assert _bits(subset._adam.second) == _bits(whole._adam.second)


def test_every_plant_evaluation_is_counted():
    task = load_task("cyclic-square")  # one sequence of 4 steps
    params = dict(model_trials=50, model_batch=4, trials=7, stop_error=1e-9, model_refit="values", probes=3)
    solution = make("sequential-network", **params).solve(task, 0)
    info = solution.info
    assert info["trials"] == 7
    assert info["model_evaluations"] == 200 and info["probe_evaluations"] == 7 * 4 * 3
    assert info["plant_evaluations"] == 200 + 7 * 4 + 7 * 4 * 3
    assert info["model_refits"] == 6  # after trials 1-6: the 7th ends learning, its model kept
    assert info["plant_jacobians"] == 0 and info["check_evaluations"] == 0  # no retries: a diagnostic
    frozen = make("sequential-network", **dict(params, model_refit="none")).solve(task, 0).info
    assert frozen["plant_evaluations"] == 200 + 7 * 4 and frozen["probe_evaluations"] == 0
    oracle = make("sequential-network", **dict(params, model_refit="none", jacobian="plant")).solve(task, 0).info
    assert oracle["plant_jacobians"] == 7 * 4


@pytest.mark.parametrize("name", ["cyclic-square", "two-arm"])
def test_with_every_option_on_a_batched_run_equals_its_networks_one_by_one_to_the_bit(name):
    task, seeds = load_task(name), [2, 0, 1]
    many = make("sequential-network", **EVERYTHING).solve_many(task, seeds)
    assert {s.info["model_attempts"] for s in many} == {3}
    for seed, batched in zip(seeds, many):
        single = make("sequential-network", **EVERYTHING).solve(task, seed)
        for a, b in zip(single.x, batched.x):
            np.testing.assert_array_equal(a, b)
        assert single.info == batched.info
        for r, s in zip(single.history, batched.history):
            assert r.iteration == s.iteration
            for a, b in zip(r.x, s.x):
                assert (a is None and b is None) or np.array_equal(a, b)


@pytest.mark.parametrize(
    "overrides, words",
    [
        (dict(model_refit="derivatives", probes=0), "needs probes >= 1"),
        (dict(model_refit="model"), "model_refit must be one of none, values, derivatives, both"),
        (dict(model_span=0.0), r"model_span must be in \(0.0, 1.0\]"),
        (dict(model_retries=-1), "model_retries must be an integer >= 0"),
        (dict(model_optimizer="sgd"), "model_optimizer must be one of momentum, adam"),
        (dict(replay_size=0), "replay_size must be an integer >= 1"),
    ],
)
def test_bad_model_options_name_the_parameter(overrides, words):
    with pytest.raises(ParameterError, match=words):
        make("sequential-network", **overrides)
