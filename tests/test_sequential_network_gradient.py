"""The sequential network's eq. (13) update is the gradient of eq. (12).

The explicit update (the error sent back through the model's Jacobian transpose, the smoothness
terms at steps ``i`` and ``i - 1``, the rest backpropagated into the network) must equal Torch's
autograd of eq. (12) in which ``c`` enters through its first-order use (the model's Jacobian
where eq. 13 uses it, the plant's with ``jacobian = "plant"``), and finite differences of that
functional, for every kind of constraint of the task model.
"""

from __future__ import annotations

import numpy as np
import pytest
import torch

import robots
from methods.sequential_network import learner
from methods.sequential_network.eq13 import Objective, terms
from methods.sequential_network.params import SequentialNetworkParams
from methods.sequential_network.trial import teacher_forced
from workbench import load_task
from workbench.model.constraints import TargetConstraint
from workbench.model.functions import Components, SquaredDistance
from workbench.model.task import (
    ArticulatoryConstraint,
    Criterion,
    GainSchedule,
    Sequence,
    Smoothness,
    Task,
)

LAMBDA = 0.37  # any smoothness weight: the identity holds for each


def every_kind_task(second_step: str = "ge") -> Task:
    """Manipulator I with eq, le, ge, range and free components, a full Gamma, weighted and masked
    smoothness in the joint domain with a posture term, a hard constraint and a criterion. The
    second step's first component is of kind ``second_step``: ``eq`` makes it a step with one
    row in force and one free, where ``H Gamma H`` and ``Gamma H`` differ."""
    build = TargetConstraint.build
    steps = (
        build([0.5, -0.2]),
        build([0.45, np.nan], kinds=[second_step, "free"]),
        build([np.nan, 0.0], kinds=["range", "le"], lower=[0.1, np.nan], upper=[0.15, np.nan]),
        build([0.1, -0.25], kinds=["le", "eq"]),
    )
    return Task(
        "every-kind",
        robots.load("manipulator-1"),
        (Sequence("s", steps, cyclic=True),),
        gain=np.array([[2.0, 0.5], [0.5, 1.0]]),
        smoothness=Smoothness(
            weight=np.array([1.0, 2.0, 0.5, 1.0, 1.5, 1.0]),
            mask=np.array([1, 1, 1, 0, 1, 1]),
            domain="joint",
            posture=np.full(6, 0.1),
            posture_weight=0.2,
        ),
        constraints=(ArticulatoryConstraint(Components([2, 3]), build([0.3, -0.1], kinds=["ge", "le"])),),
        criteria=(Criterion(SquaredDistance(), 0.0, GainSchedule(0.3, "linear", 10)),),
    )


CASES = {
    "cyclic-square": (lambda: load_task("cyclic-square"), {}),
    "closing-step": (lambda: load_task("cyclic-square"), dict(closing_step=True)),
    "every-kind": (every_kind_task, dict(closing_step=True)),
    "mixed-rows": (lambda: every_kind_task("eq"), dict(closing_step=True)),
    "two-arm-buttons": (lambda: load_task("two-arm"), {}),
    "toy-linear": (lambda: load_task("toy-linear"), {}),
    "learned-plans": (lambda: load_task("four-squares"), dict(plans="learned", articulatory_feedback=True)),
    "plant-jacobian": (every_kind_task, dict(jacobian="plant")),
}


def setup(case: str, seed: int = 3):
    """A fresh network on the task of ``case`` and one teacher-forced pass through its sequence 0."""
    make_task, overrides = CASES[case]
    task = make_task()
    params = SequentialNetworkParams(model_trials=100, **overrides)
    generators = [torch.Generator().manual_seed(seed)]
    learned = learner.build(task, params, generators, [seed])
    learned.net.add_plans(generators, len(task.sequences), params.init_scale, params.plans == "learned")
    run = teacher_forced(learned.net, learned.model, task, 0, 0)
    return task, params, learned, run


def explicit_gradient(task, params, learned, run) -> dict[str, torch.Tensor]:
    objective = Objective.of(task, params.closing_step)
    now = terms(objective, learned.model, run, 0, trial=2, plant_rows=np.array([params.jacobian == "plant"]))
    return learned.net.gradient(run.q, run.h, run.a, now.articulatory_errors(np.array([LAMBDA])), 0)


def eq12(task, params, learned, run):
    """Eq. (12) of the pass as a function of the weights, with ``c`` linearised at the pass's
    postures through the Jacobian that eq. (13) uses, ``H`` fixed there, the inputs ``q_i`` fixed
    (their plan part follows learned plan weights)."""
    net = learned.net
    x0 = run.x.detach()
    if params.jacobian == "plant":
        M = torch.as_tensor(task.plant.jacobian(x0[0].numpy()))[None]
    else:
        M = learned.model.jacobian(x0)
    H, r0 = torch.as_tensor(run.H), torch.as_tensor(run.residual)
    Gamma, spec = torch.as_tensor(task.Gamma), task.smoothness
    W = torch.as_tensor(spec.matrix(task.plant.dof))
    hard = [
        (
            c,
            torch.as_tensor(c.constraint.reference(c.function.value(x0[0].numpy()))),
            torch.as_tensor(c.constraint.H(c.function.value(x0[0].numpy()))),
        )
        for c in task.constraints
    ]

    def J(weights: dict[str, torch.Tensor]) -> torch.Tensor:
        P = net.plan_units
        q = run.q
        if "plan.weight" in weights:
            plan = torch.tanh(weights["plan.weight"][:, :, 0] / 2)
            q = torch.cat([plan[:, None].expand(-1, q.shape[1], -1), q[..., P:]], dim=-1)
        h = torch.sigmoid(q @ weights["hidden.weight"].transpose(1, 2) + weights["hidden.bias"][:, None])
        a = h @ weights["output.weight"].transpose(1, 2) + weights["output.bias"][:, None]
        x = net.output(a)
        e = r0 - H * (M @ (x - x0)[..., None])[..., 0]  # H (y* - c(x)), c linearised
        value = 0.5 * ((e @ Gamma) * e).sum()
        for constraint, reference, mask in hard:
            r = mask * (reference - constraint.function.torch(x[0]))
            value = value + 0.5 * (r * r).sum()
        for criterion in task.criteria:
            k = criterion.function.torch(x[0]) - criterion.target
            value = value + 0.5 * criterion.gain(2) * (k * k).sum()
        d = task.plant.articulation.torch_to_joint(x) if spec.domain == "joint" else x
        diffs = d[:, 1:] - d[:, :-1]
        if params.closing_step and task.sequences[0].cyclic:
            diffs = torch.cat([diffs, d[:, :1] - d[:, -1:]], dim=1)
        temporal = 0.5 * ((diffs @ W.T) * diffs).sum()
        if spec.posture_weight > 0:
            temporal = temporal + spec.posture_weight * ((x - torch.as_tensor(spec.posture)) ** 2).sum()
        return value + LAMBDA * temporal

    return J


@pytest.mark.parametrize("case", list(CASES))
def test_eq13_equals_autograd_of_eq12(case):
    task, params, learned, run = setup(case)
    explicit = explicit_gradient(task, params, learned, run)
    weights = {k: v.clone().requires_grad_(True) for k, v in learned.net.weights.items()}
    eq12(task, params, learned, run)(weights).backward()
    for name, grad in explicit.items():
        auto = weights[name].grad
        assert torch.linalg.norm(grad - auto) <= 1e-10 * torch.linalg.norm(auto), name


@pytest.mark.parametrize("case", ["every-kind", "learned-plans", "plant-jacobian"])
def test_eq13_equals_finite_differences_of_eq12(case):
    task, params, learned, run = setup(case)
    explicit = explicit_gradient(task, params, learned, run)
    J = eq12(task, params, learned, run)
    weights = {k: v.clone() for k, v in learned.net.weights.items()}
    rng = np.random.default_rng(0)
    h = 1e-6
    for name, w in weights.items():
        for flat in rng.choice(w.numel(), size=min(6, w.numel()), replace=False):
            index = np.unravel_index(flat, w.shape)
            up, down = {k: v.clone() for k, v in weights.items()}, {k: v.clone() for k, v in weights.items()}
            up[name][index] += h
            down[name][index] -= h
            numeric = float(J(up) - J(down)) / (2 * h)
            scale = max(abs(numeric), 1e-3 * float(explicit[name].abs().max()))
            assert abs(float(explicit[name][index]) - numeric) <= 1e-6 * scale, (name, index)


def test_plant_jacobian_gives_the_exact_gradient_of_eq12():
    """With ``jacobian = "plant"`` and equality targets the update is the exact gradient of eq. (12)
    itself, the plant entering through its differentiable Torch kinematics."""
    task, params, learned, run = setup("cyclic-square")
    params = SequentialNetworkParams(model_trials=100, jacobian="plant")
    explicit = explicit_gradient(task, params, learned, run)
    net = learned.net
    targets = torch.as_tensor(np.array([s.target for s in task.sequences[0].steps]))
    weights = {k: v.clone().requires_grad_(True) for k, v in net.weights.items()}
    h = torch.sigmoid(run.q @ weights["hidden.weight"].transpose(1, 2) + weights["hidden.bias"][:, None])
    x = net.output(h @ weights["output.weight"].transpose(1, 2) + weights["output.bias"][:, None])
    e = targets - task.plant.torch_fk(x[0])
    d = x[0, 1:] - x[0, :-1]
    (0.5 * (e * e).sum() + LAMBDA * 0.5 * (d * d).sum()).backward()
    for name, grad in explicit.items():
        assert torch.allclose(grad, weights[name].grad, rtol=1e-9, atol=1e-13), name
