"""Direct inverse modelling (footnote 2): it meets the non-redundant control and fails, by
averaging, on the redundant arm."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from workbench import Sequence, Task, load_task, make, run
from workbench.errors import ParameterError
from workbench.model.constraints import TargetConstraint
from workbench.model.functions import Components
from workbench.model.plants import load_plant
from workbench.model.task import ArticulatoryConstraint
from workbench.testing import solved

SMALL = dict(samples=200, epochs=3, hidden=[8])  # for tests of plumbing, not of accuracy


@pytest.mark.slow  # 150 epochs of a full training: 10-20 s a seed
@pytest.mark.parametrize("seed", [0, 1])  # measured over seeds 0-4: max error 0.0015-0.0045
def test_positive_control_meets_the_non_redundant_targets(seed):
    # seed 0 without the argument: the same cached run as the conformance checks
    row = solved("direct-inverse", "planar-2link-arc", *([seed] if seed else [])).row()
    assert row["status"] == "satisfied", f"max error {row['max_error']:.4f}: {row['message']}"


def test_on_the_redundant_arm_it_answers_the_average_posture_which_misses():
    task = load_task("cyclic-square")
    row = solved("direct-inverse", "cyclic-square").row()
    assert row["max_error"] > 0.1 and row["rms_error"] > 0.1  # measured 0.14-0.17 over seeds 0-4
    method = make("direct-inverse")
    answers = method.solve(task, 0).x[0]
    rng = np.random.default_rng(0)
    plant = task.plant
    for step, x_net in zip(task.sequences[0].steps, answers):
        y_star = step.target
        # Exact solutions for y*: any arm posture, with the base (t = 0.5 (x1, x2)) moved under
        # it. Uniform x has them uniform over the arm units, so their mean is E[x | c(x) = y*].
        arm = rng.uniform(-1, 1, (4000, 4))
        base = 2 * (y_star - plant.fk(np.hstack([np.zeros((len(arm), 2)), arm])))
        solutions = np.hstack([base, arm])[np.all(np.abs(base) <= 1, axis=1)]
        assert np.abs(plant.fk(solutions) - y_star).max() < 1e-12
        mean = solutions.mean(axis=0)
        spread = np.sqrt(np.mean(np.sum((solutions - mean) ** 2, axis=1)))
        assert np.linalg.norm(x_net - mean) < 0.15 * spread  # the network learned the mean ...
        assert np.linalg.norm(plant.fk(mean) - y_star) > 0.1  # ... which is no solution
        assert np.linalg.norm(plant.fk(x_net) - y_star) > 0.1


def test_buttons_keep_the_better_endpoint_answer():
    task = load_task("two-arm")
    method = make("direct-inverse", **SMALL)
    x = method.solve(task, 0).x[0]
    assert set(method.networks_) == {(0, 1), (2, 3)}  # one network per endpoint
    for step, posture in zip(task.sequences[0].steps, x):
        candidates = [method.networks_[group].answer(step.button[None, :])[0] for group in step.endpoints]
        best = min(step.error(task.plant.fk(c)) for c in candidates)
        assert step.error(task.plant.fk(posture)) == best


def test_a_second_task_on_the_same_plant_reuses_the_networks():
    method = make("direct-inverse", **SMALL)
    method.solve(load_task("cyclic-square"), 0)
    network = method.networks_[(0, 1)]
    again = run(method, load_task("shifted-square"), 0)
    assert method.networks_[(0, 1)] is network
    np.testing.assert_array_equal(again.solution.x[0], method.answer(load_task("shifted-square"))[0])
    # nothing trained now, and the same answers and history as a fresh instance's; the sampling
    # and training it reused are charged to its clock: its epochs stamped as they were trained
    fresh = run(make("direct-inverse", **SMALL), load_task("shifted-square"), 0)
    model = method._models[next(reversed(method._models))]
    trained = np.cumsum(model.epoch_seconds[(0, 1)])
    np.testing.assert_allclose(again.history.seconds - again.history.seconds[0], trained - trained[0], atol=1e-12)
    assert again.history.seconds[-1] >= model.sampling_seconds + trained[-1] > 0
    assert again.wall_s >= again.history.seconds[-1]
    np.testing.assert_array_equal(again.history.error, fresh.history.error)
    np.testing.assert_array_equal(again.solution.x[0], fresh.solution.x[0])
    method.solve(load_task("cyclic-square"), 1)  # another seed: new samples, new networks
    assert method.networks_[(0, 1)] is not network


def test_history_records_the_answers_after_each_epoch():
    method = make("direct-inverse", **SMALL)
    task = load_task("toy-linear")
    solution = method.solve(task, 0)
    assert [r.iteration for r in solution.history] == [1, 2, 3]
    assert set(method.losses_) == {(0,), (1,)}  # one network per pattern of constrained components
    first = method.networks_[(0,)].snapshots[0]
    with torch.no_grad():  # epoch 1's answer to step 1 is the network with its weights after epoch 1
        expected = method.networks_[(0,)](torch.tensor([[1.6]], dtype=torch.float64), first).numpy()[0]
    np.testing.assert_array_equal(solution.history[0].x[0][0], expected)
    np.testing.assert_array_equal(solution.history[-1].x[0], solution.x[0])
    adam = make("direct-inverse", optimizer="adam", **SMALL).solve(task, 0)
    assert len(adam.history) == 3


def one_step_task(**kwargs) -> Task:
    step = TargetConstraint.build([0.3, 0.1], kinds=["eq", "le"])
    return Task("t", load_plant("manipulator-1"), (Sequence("s", (step,)),), **kwargs)


@pytest.mark.parametrize(
    "task, words",
    [
        (one_step_task(), "cannot express the 'le' component 1 of step 0"),
        (
            Task(
                "t",
                load_plant("manipulator-1"),
                (Sequence("s", (TargetConstraint.build([0.3, 0.1]),)),),
                constraints=(ArticulatoryConstraint(Components([2]), TargetConstraint.build([0.0], ["ge"])),),
            ),
            "hard constraints on x",
        ),
    ],
    ids=["inequality", "hard-constraint"],
)
def test_constraints_no_input_can_express_fail_with_the_reason(task, words):
    row = run(make("direct-inverse"), task, 0).row()
    assert row["status"] == "failed" and words in row["message"]


@pytest.mark.parametrize(
    "overrides, words",
    [
        (dict(hidden=[]), "hidden"),
        (dict(hidden=[4, 0]), "hidden"),
        (dict(samples=1), "samples"),
        (dict(epochs=0), "epochs"),
        (dict(optimizer="sgd"), "optimizer"),
        (dict(learning_rate=-1.0), "learning_rate"),
        (dict(batch_size=0), "batch_size"),
        (dict(validation=1.0), "validation"),
        (dict(rtol=-0.1), "rtol"),
        (dict(patience=0), "patience"),
    ],
)
def test_bad_parameters_name_the_parameter(overrides, words):
    with pytest.raises(ParameterError, match=words):
        make("direct-inverse", **overrides)
