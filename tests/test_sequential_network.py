"""The sequential-network learner: architecture, forward model, teacher forcing, batching, recall,
warm starts and parameters. Its gradient is tested in ``test_sequential_network_gradient.py``;
the conformance suite runs it on every standard task."""

from __future__ import annotations

import gc
import math
import subprocess
import sys

import numpy as np
import pytest
import torch

from methods.sequential_network import SequentialNetworkParams, learner
from methods.sequential_network.eq13 import Objective, terms
from methods.sequential_network.forward_model import identify
from methods.sequential_network.network import StateDynamics, views
from methods.sequential_network.params import REFINED
from methods.sequential_network.trial import ForcedStates, start_state, stepwise_pass, teacher_forced
from workbench import evaluate, load_task, make, run
from workbench.errors import ParameterError, WorkbenchError
from workbench.measure.history import Recording
from workbench.measure.metrics import judge
from workbench.model.constraints import TargetConstraint
from workbench.model.task import Sequence, Task

QUICK = dict(model_trials=200, trials=60)
"""Small budgets for tests of the machinery, not of the learning."""


def test_registering_the_method_does_not_import_torch():
    # Through its entry point, as every command finds it (the other methods are not ours to judge).
    code = (
        "import sys\n"
        "from workbench.interface import registry\n"
        "registry.get('sequential-network')\n"
        "print('sequential-network' in registry._registry, 'torch' in sys.modules)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["True", "False"]


def test_state_dynamics_oscillate_with_the_phase_and_radius():
    dynamics = StateDynamics.from_phase(2 * math.pi / 5, 0.9, 0.05, target_dim=4)
    assert dynamics.size == 4
    assert torch.equal(dynamics.initial(1), torch.tensor([[0.0, 1.0, 0.0, 1.0]], dtype=torch.float64))
    A = torch.stack(
        [dynamics.step(e[None], torch.zeros(1, 4), torch.zeros(1, 6))[0] for e in torch.eye(4, dtype=torch.float64)],
        dim=1,
    )  # columns: images of e_k
    eigenvalues = torch.linalg.eigvals(A)
    assert torch.allclose(eigenvalues.abs(), torch.full((4,), 0.9, dtype=torch.float64))
    assert torch.allclose(eigenvalues.angle().abs(), torch.full((4,), 2 * math.pi / 5, dtype=torch.float64))
    fed = dynamics.step(torch.zeros(1, 4), torch.tensor([[1.0, 2.0, 3.0, 4.0]]), torch.zeros(1, 6))
    assert torch.allclose(fed, 0.05 * torch.tensor([[1.0, 2.0, 3.0, 4.0]], dtype=torch.float64))
    assert learner.default_phase(load_task("cyclic-square")) == pytest.approx(math.pi / 2)


def test_articulatory_feedback_adds_first_order_filters():
    dynamics = StateDynamics.from_phase(1.0, 0.9, 0.5, target_dim=2, articulatory=6, decay=0.25)
    s = dynamics.initial(1)
    assert s.shape == (1, 8) and torch.all(s[0, 2:] == 0)
    x = torch.linspace(-1, 1, 6, dtype=torch.float64)[None]
    after = dynamics.step(torch.ones(1, 8, dtype=torch.float64), torch.zeros(1, 2), x)
    assert torch.allclose(after[0, 2:], 0.25 + 0.5 * x[0])


def test_forward_model_learns_and_reports_its_error():
    task = load_task("cyclic-square")
    found = identify(task.plant, [torch.Generator().manual_seed(0)], 4, 2000, 10, 0.3, 0.9, 0.5)
    assert found.curve[0, -1] < 0.5 * found.curve[0, 0]
    assert 0 < found.rms_error[0] < 0.12  # workspace units; the arm reaches 0.9
    model = found.model
    x = torch.rand(1, 5, 6, generator=torch.Generator().manual_seed(1), dtype=torch.float64) * 2 - 1
    v = torch.randn(1, 5, 2, generator=torch.Generator().manual_seed(2), dtype=torch.float64)
    vjp = model.vjp(x, v)
    assert torch.allclose(vjp, (v[..., None, :] @ model.jacobian(x))[..., 0, :], atol=1e-14)
    x.requires_grad_(True)
    (model(x) * v).sum().backward()
    assert torch.allclose(vjp, x.grad, atol=1e-14)


def test_model_distortion_has_the_given_fraction_of_the_weights_power():
    plant = load_task("cyclic-square").plant
    model = identify(plant, [torch.Generator().manual_seed(0)], 40, 50, 10, 0.3, 0.9, 0.5).model
    noisy = model.distorted(0.5, [torch.Generator().manual_seed(1)])
    ratio = (noisy.V_h - model.V_h).pow(2).mean() / model.V_h.pow(2).mean()
    assert 0.35 < float(ratio) < 0.65  # 240 samples of a chi-square around one half
    assert model.distorted(0.0, []) is model


def test_teacher_forcing_feeds_targets_and_actual_outputs():
    """Eq components feed back their external target, free components the target units'
    output, inequalities the output clipped into their interval."""
    plant = load_task("cyclic-square").plant
    steps = (
        TargetConstraint.build([0.3, np.nan]),
        TargetConstraint.build([0.2, 9.0], kinds=["ge", "le"]),
        TargetConstraint.build([0.3, 0.0]),
    )
    task = Task("mixed", plant, (Sequence("s", steps),))
    params = SequentialNetworkParams(model_trials=50, radius=0.5, phase=1.0, feedback_gain=0.5)
    generators = [torch.Generator().manual_seed(0)]
    learned = learner.build(task, params, generators, [0])
    learned.net.add_plans(generators, 1, params.init_scale, False)
    run = teacher_forced(learned.net, learned.model, task, 0, 0)
    dynamics, states = learned.net.dynamics, run.q[0, :, params.plan_units :]
    unforced = [
        dynamics.step(states[i][None], torch.zeros(1, 2, dtype=torch.float64), run.x[:, i])[0] for i in range(2)
    ]
    fed = [(states[i + 1] - unforced[i]) / dynamics.beta for i in range(2)]  # s' = A s + beta y
    outputs = learned.model(run.x)[0]
    assert fed[0][0] == pytest.approx(0.3) and fed[0][1] == pytest.approx(float(outputs[0, 1]))
    assert fed[1][0] == pytest.approx(max(0.2, float(outputs[1, 0])))
    assert fed[1][1] == pytest.approx(min(9.0, float(outputs[1, 1])))


def _pass_and_gradient(task: Task, seeds: list[int], stepwise: bool = False):
    """A fresh batch of networks for ``seeds`` on ``task``: one teacher-forced pass through its
    sequence 0 (the stepwise one if asked) and the eq. (13) gradient of that pass."""
    params = SequentialNetworkParams(model_trials=50)
    generators = [torch.Generator().manual_seed(seed) for seed in seeds]
    learned = learner.build(task, params, generators, seeds)
    learned.net.add_plans(generators, len(task.sequences), params.init_scale, False)
    run = (
        stepwise_pass(learned.net, learned.model, task, 0, 0)
        if stepwise
        else teacher_forced(learned.net, learned.model, task, 0, 0)
    )
    now = terms(Objective.of(task, True), learned.model, run, 0, 0)
    return run, learned.net.gradient(run.q, run.h, run.a, now.articulatory_errors(np.full(len(seeds), 0.3)), 0)


def test_forced_states_only_where_every_fed_back_value_is_a_target():
    dynamics = StateDynamics.from_phase(1.0, 0.9, 0.05, target_dim=2)
    square = load_task("cyclic-square").sequences[0].steps
    forced = ForcedStates.of(square, dynamics)
    assert forced is not None and forced.s.shape == (4, 2)
    np.testing.assert_array_equal(forced.targets, [step.target for step in square])
    assert ForcedStates.of(load_task("two-arm").sequences[0].steps, dynamics) is None  # buttons
    assert ForcedStates.of((TargetConstraint.build([0.3, np.nan]),), dynamics) is None  # a don't-care
    assert ForcedStates.of((TargetConstraint.build([0.3, 0.1], kinds=["eq", "ge"]),), dynamics) is None
    with_filters = StateDynamics.from_phase(1.0, 0.9, 0.05, target_dim=2, articulatory=6)
    assert ForcedStates.of(square, with_filters) is None  # articulatory feedback


@pytest.mark.parametrize("name", ["cyclic-square", "four-squares"])
def test_forced_pass_equals_the_stepwise_pass_bit_for_bit(name):
    task = load_task(name)
    forced, forced_grads = _pass_and_gradient(task, [0, 1, 2])
    stepwise, stepwise_grads = _pass_and_gradient(task, [0, 1, 2], stepwise=True)
    for field in ("q", "h", "a", "x"):
        assert torch.equal(getattr(forced, field), getattr(stepwise, field)), field
    np.testing.assert_array_equal(forced.residual, stepwise.residual)
    np.testing.assert_array_equal(forced.H, stepwise.H)
    for key, grad in forced_grads.items():
        assert torch.equal(grad, stepwise_grads[key]), key


def test_forced_pass_of_a_batch_equals_its_single_runs_bit_for_bit():
    task = load_task("cyclic-square")
    for size in (3, 64):
        run, grads = _pass_and_gradient(task, list(range(size)))
        for b in sorted({0, 1, size - 1}):
            one, one_grads = _pass_and_gradient(task, [b])
            assert torch.equal(run.x[b], one.x[0]) and np.array_equal(run.residual[b], one.residual[0])
            for key, grad in grads.items():
                assert torch.equal(grad[b], one_grads[key][0]), (size, b, key)


def test_packed_weights_are_views_and_the_gradient_fills_a_given_buffer():
    task = load_task("four-squares")
    params = SequentialNetworkParams(model_trials=50, plans="learned")
    generators = [torch.Generator().manual_seed(seed) for seed in (0, 1)]
    learned = learner.build(task, params, generators, [0, 1])
    learned.net.add_plans(generators, len(task.sequences), params.init_scale, True)
    before = {name: w.clone() for name, w in learned.net.weights.items()}
    flat = learned.net.pack()
    assert flat.shape == (2, sum(w[0].numel() for w in before.values()))
    for name, w in learned.net.weights.items():
        assert torch.equal(w, before[name]), name
        assert w.untyped_storage().data_ptr() == flat.untyped_storage().data_ptr(), name  # a view
    run = teacher_forced(learned.net, learned.model, task, 1, 1)
    descent = terms(Objective.of(task, False), learned.model, run, 1, 0).articulatory_errors(np.full(2, 0.3))
    buffer = torch.full_like(flat, np.nan)
    written = learned.net.gradient(run.q, run.h, run.a, descent, 1, out=views(buffer, learned.net.weights))
    fresh = learned.net.gradient(run.q, run.h, run.a, descent, 1)
    assert not buffer.isnan().any()
    for name, grad in fresh.items():
        assert torch.equal(written[name], grad), name


def test_trial_records_hold_the_sequences_performed_since_the_last_kept_one():
    x = [np.full((2, 3, 6), float(k)) for k in range(4)]  # trial k's postures (B = 2 networks)
    for every, kept in ((1, [1, 2, 3]), (2, [2, 3])):
        records = learner.TrialRecords(networks=2, m=2, clock=Recording(every))
        for t, j in ((1, 0), (2, 1), (3, 0)):
            records.trial(t, j, x[t], active=np.array([True, t < 3]))  # network 1 stops after trial 2
        records.recall_all([3, 2], [x[0], x[0]])
        trials = [r for r in records.records[0] if r.kind == "trial"]
        assert [r.iteration for r in trials] == kept
        last = trials[-1]
        assert last.x[0][0, 0] == 3.0 and last.x[1] is None  # sequence 1 as in the record before
        assert trials[-2].x[1][0, 0] == 2.0 and (trials[-2].x[0] is None) == (every == 1)
        assert records.records[0][-1].kind == "recall" and records.records[0][-1].iteration == 3
        assert [r.iteration for r in records.records[1]][-1] == 2  # network 1: its own last trial


def test_the_trials_hold_the_collector_off_and_leave_it_as_it_was(monkeypatch):
    """The trials run with the cyclic garbage collector off, make no cycles for it to find, and
    leave it as they found it, on or off."""
    task = load_task("cyclic-square")
    method = make("sequential-network", model_trials=50, model_batch=4, trials=8, stop_error=1e-9)
    method.solve_many(task, [0, 1])  # first calls (imports, caches) out of the way
    seen = []
    original = learner.teacher_forced

    def watched(*args, **kwargs):
        seen.append(gc.isenabled())
        return original(*args, **kwargs)

    monkeypatch.setattr(learner, "teacher_forced", watched)
    try:
        for enabled in (True, False):
            (gc.enable if enabled else gc.disable)()
            gc.collect()
            method.solve_many(task, [0, 1])
            assert gc.isenabled() is enabled
            assert gc.collect() == 0
    finally:
        gc.enable()
    assert seen and not any(seen)


@pytest.mark.parametrize(
    "name, overrides",
    [
        ("cyclic-square", dict(trials=60)),
        ("two-arm", dict(trials=40)),
        (
            "four-squares",
            dict(
                trials=24,
                plans="learned",
                articulatory_feedback=True,
                update="pass",
                optimizer="adam",
                learning_rate=0.05,
            ),
        ),
        ("cyclic-square", dict(REFINED, stop_error=30.0, trials=10, refine_trials=40)),
    ],
    ids=["cyclic", "buttons", "learned-plans-adam", "refinement"],
)
def test_batched_networks_equal_their_single_runs(name, overrides):
    task, seeds = load_task(name), [4, 0]
    overrides = dict(overrides, model_trials=100)
    many = make("sequential-network", **overrides).solve_many(task, seeds)
    for seed, batched in zip(seeds, many):
        single = make("sequential-network", **overrides).solve(task, seed)
        assert len(single.history) == len(batched.history)
        for a, b in zip(single.x, batched.x):
            np.testing.assert_allclose(a, b, rtol=0, atol=1e-10)
        errors = judge(task, single)[1].error, judge(task, batched)[1].error
        np.testing.assert_allclose(*errors, rtol=0, atol=1e-10)


def test_same_seed_same_numbers_other_seed_other_numbers():
    task = load_task("cyclic-square")
    first, again, other = (make("sequential-network", **QUICK).solve(task, s) for s in (5, 5, 6))
    np.testing.assert_array_equal(first.x[0], again.x[0])
    assert not np.allclose(first.x[0], other.x[0])


def test_history_info_and_recall():
    task = load_task("cyclic-square")
    method = make("sequential-network")
    result = run(method, task, 0)
    solution, history = result.solution, result.history
    trials = [r for r, kind in enumerate(history.kind) if kind == "trial"]
    recalls = [r for r, kind in enumerate(history.kind) if kind == "recall"]
    assert list(history.iteration[trials]) == list(range(1, len(trials) + 1))
    assert solution.info["trials"] == len(trials) and 0 < solution.info["model_rms_error"] < 0.2
    # the learner stops when its trial error is within stop_error x tolerance: so it is, as the
    # workbench evaluates the trial's postures on the plant
    assert history.error[trials[-1]] <= 0.2 * task.tolerance < history.error[trials[0]]
    # a recall every recall_every (25) trials, and the last one is the solution
    assert list(history.iteration[recalls]) == [*range(25, len(trials), 25), len(trials)]
    assert recalls[-1] == len(history) - 1 and history.error[-1] == result.metrics.max_error
    assert len(solution.info["model_curve"]) == 20  # one RMS per 100 identification trials
    np.testing.assert_array_equal(method.recall(task)[0][0], solution.x[0])
    assert result.metrics.satisfied


def test_recall_from_other_states_dynamics_and_feedback():
    task = load_task("cyclic-square")
    method = make("sequential-network", **QUICK)
    method.solve(task, 0)
    free = method.recall(task, n_steps=12, state=np.array([0.3, -0.2]))[0]
    assert free.shape == (1, 12, 6) and np.all(np.abs(free) < 1)
    slow = method.recall(task, n_steps=16, phase=math.pi / 8)[0]
    assert slow.shape == (1, 16, 6)
    np.testing.assert_array_equal(slow[0, 0], method.recall(task)[0][0, 0])  # same start state
    sensed, targets = method.recall(task, feedback="sensed")[0], method.recall(task)[0]
    np.testing.assert_array_equal(sensed[0, 0], targets[0, 0])  # the first step precedes feedback
    assert not np.array_equal(sensed[0, 1:], targets[0, 1:])
    with pytest.raises(WorkbenchError, match="no plan learned for sequence"):
        method.recall(load_task("line-a"))


def test_warm_start_keeps_the_model_and_learns_a_second_task():
    first, second = load_task("cyclic-square"), load_task("shifted-square")
    method = make("sequential-network", warm_start=True, **QUICK)
    method.solve(first, 0)
    model = method.learned_.model
    method.solve(second, 0)
    assert torch.equal(method.learned_.model.V_h, model.V_h)  # the frozen model is kept
    assert method.learned_.plan_names == ["ccw", "ccw-shifted"]
    assert method.recall(first)[0].shape == (1, 4, 6)  # the first task's plan is still there
    with pytest.raises(WorkbenchError, match="drive a plant of 6 units"):
        method.solve(load_task("toy-linear"), 0)
    with pytest.raises(WorkbenchError, match="has not learned anything yet"):
        make("sequential-network").recall(first)


def test_study_options_run():
    task = load_task("cyclic-square")
    for overrides in (
        dict(jacobian="plant"),
        dict(model_distortion=0.5),
        dict(plans="learned"),
        dict(articulatory_feedback=True),
        dict(closing_step=True),
        dict(update="pass"),
        dict(optimizer="adam", learning_rate=0.03),
        dict(recall_feedback="sensed"),
    ):
        solution = make("sequential-network", **QUICK, **overrides).solve(task, 1)
        assert solution.status == "ok" and np.all(np.isfinite(solution.x[0])), overrides


def test_refinement_keeps_learning_after_the_stop_condition():
    task = load_task("cyclic-square")
    solution = make("sequential-network", **dict(REFINED, refine_trials=30)).solve(task, 0)
    start = solution.info["refine_start"]
    assert start is not None and solution.info["trials"] >= start + 30
    assert evaluate(task, solution).satisfied


@pytest.mark.parametrize(
    "overrides, words",
    [
        (dict(hidden_units=0), "hidden_units must be an integer >= 1"),
        (dict(plans="local"), "plans must be one of random, learned"),
        (dict(radius=1.5), r"radius must be in \(0.0, 1.0\]"),
        (dict(phase=4.0), r"phase must be in \(0, pi\)"),
        (dict(momentum=1.0), r"momentum must be in \[0.0, 1.0\)"),
        (dict(learning_rate=-1.0), "learning_rate must be in"),
        (dict(refine_trials=-1), "refine_trials must be an integer >= 0"),
    ],
)
def test_bad_parameters_name_the_parameter(overrides, words):
    with pytest.raises(ParameterError, match=words):
        make("sequential-network", **overrides)


def test_units_without_bounds_are_linear():
    from workbench.model.plants import LinearPlant

    task = Task(
        "free",
        LinearPlant(np.eye(2)),
        (Sequence("s", (TargetConstraint.build([0.5, -0.8]), TargetConstraint.build([0.6, -0.8]))),),
    )
    method = make("sequential-network", model_trials=500, learning_rate=0.1)
    solution = method.solve(task, 0)
    assert evaluate(task, solution).satisfied
    assert method.learned_.net.output.half.tolist() == [0.0, 0.0]  # x = a


@pytest.mark.filterwarnings("ignore::RuntimeWarning")
def test_divergence_gives_failed_solutions_that_say_why():
    from workbench.model.plants import LinearPlant

    task = Task("free", LinearPlant(np.eye(2)), (Sequence("s", (TargetConstraint.build([0.5, -0.8]),)),))
    method = make("sequential-network", model_trials=100, trials=20, learning_rate=1e200)
    solutions = method.solve_many(task, [0, 1])
    assert all(s.status == "failed" and "diverged after trial" in s.message for s in solutions)


def test_every_parameter_has_a_source_and_paper_holds_only_the_papers():
    from dataclasses import fields

    from methods.sequential_network.params import (
        PAPER,
        SOURCES,
        SequentialNetworkParams,
    )

    names = {f.name for f in fields(SequentialNetworkParams)}
    assert set(SOURCES) == names
    assert all(source.startswith(("paper: ", "ours")) for source in SOURCES.values())
    stated = {name for name, source in SOURCES.items() if source.startswith("paper: ")}
    # PAPER sets what the paper states, plus the zeros and defaults that switch off what it lacks
    switched_off = {
        "refine_trials",
        "lambda_floor",
        "multiplier_rate",
        "refine_jacobian",
        "momentum",
        "update",
        "model_batch",
        "model_momentum",
    }
    assert set(PAPER) <= stated | switched_off
    SequentialNetworkParams(**PAPER)  # a valid parameter set


def test_periodic_start_state_is_the_orbit_teacher_forcing_returns_to():
    task = load_task("cyclic-square")
    sequence = task.sequences[0]
    dynamics = StateDynamics.from_phase(2 * math.pi / 4, 0.8, 0.5, 2)
    assert start_state(sequence, dynamics, "unit") is None  # <0, 1>, as before
    s1 = start_state(sequence, dynamics, "periodic")
    forced = ForcedStates.of(sequence.steps, dynamics, s1)
    after = dynamics.step(forced.s[-1:], torch.as_tensor(forced.targets[-1:]), None)
    assert torch.allclose(after, s1, atol=1e-12) and not torch.allclose(s1, dynamics.initial(1))
    with pytest.raises(ValueError, match="radius"):
        StateDynamics.from_phase(2 * math.pi / 4, 1.0, 0.5, 2).periodic(torch.as_tensor(forced.targets))
