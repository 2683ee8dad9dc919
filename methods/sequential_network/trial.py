"""One learning trial (eq. 13) and one free run (recall) of ``B`` sequential networks.

A learning trial on sequence ``j`` ("Simulations"): the plan ``p_j`` is clamped, the state
started at ``<0, 1>`` (or, with ``start_state = "periodic"``, on its periodic orbit:
:func:`start_state`), and at every step ``i`` activation passes forward to the articulatory
units ``x_i``, to the real plant ``y_i = c(x_i)`` (Pinocchio) and to the model's target units
``y'_i = c'(x_i)``. The step's constraint in force is chosen at ``y_i``
(``step.resolve(y_i)``: for a button, the endpoint nearest to it, again at every step) and gives
the masked error ``H_i (y*_i - c(x_i)) = step.residual(y_i)``. Then the state units receive the
*teacher-forced* target values (footnote 19): the constraint's interval applied to the target
units' outputs, ``clip(y'_i, lo_i, hi_i)``, which is the external target ``y*_i`` on an ``eq``
component, the actual output on a don't-care, and on an inequality or range the actual output
where it is met and the violated bound where it is not.

After the pass, eq. (13) is formed at the articulatory units: the weighted error
``H_i Gamma H_i (y*_i - c(x_i))`` sent back through the frozen model's Jacobian transpose (or the
plant's); for a diagonal ``Gamma`` this is eq. (13)'s ``Gamma H_i (y*_i - c(x_i))``, and for a full
one it keeps a don't-care from receiving error through ``Gamma``'s off-diagonal terms (the
gradient of ``1/2 |H (y* - c)|^2_Gamma``, as :func:`workbench.residuals.step_residual` weighs the
rows in force). The hard constraints on ``x`` and the optimality criteria (their gains at the
trial's ``g(t)``) enter through their own Jacobians, and the smoothness terms
``-lambda Lambda G (x_i - x_{i-1})`` at step ``i`` and ``+lambda Lambda G (x_i - x_{i-1})`` at
step ``i - 1`` (in the domain ``d(x)``, with the canonical-posture term);
:meth:`SequentialNet.gradient` takes the sum into the weights.

The gradient is that of eq. (12) with the state inputs ``s_i`` held fixed (the plan part of
``q_i`` follows learned plan weights). Under teacher forcing the
fed-back values on ``eq`` components are the external targets, so on tasks of equalities the
inputs do not depend on the weights at all and the gradient is exact; where actual outputs are
fed back (don't-cares, met inequalities, articulatory feedback) their dependence on the weights
is not followed back through time, as in the paper's one-step backpropagation.

Two ways to run a pass, chosen by :func:`teacher_forced`, with the same numbers bit for bit:
when every step's constraint fixes every target component (all ``eq``, no buttons) and there is
no articulatory feedback, the state units receive ``y*_i`` whatever the weights are, so the
states are known before the trial (:class:`ForcedStates`, computed once per sequence) and the
whole pass is one batched forward over the ``n`` steps and one plant call
(:func:`forced_pass`); otherwise the fed-back values depend on the outputs and the pass goes
step by step (:func:`stepwise_pass`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from torch.nn import functional

from methods.sequential_network.forward_model import ForwardModel, plant_fk
from methods.sequential_network.network import SequentialNet, StateDynamics
from workbench.constraints import StepConstraint, TargetConstraint
from workbench.task import Sequence, Task


@dataclass(frozen=True)
class Objective:
    """The terms of eq. (12) for one task, as tensors.

    Attributes:
        task: The task.
        Gamma: ``Gamma`` (K, K), or ``None`` for the identity.
        W: The symmetric part of ``Lambda G`` (dof, dof), or ``None`` for the identity.
        closing: Per sequence, whether the closing step ``x_1 - x_n`` is in the gradient.
    """

    task: Task
    Gamma: torch.Tensor | None
    W: torch.Tensor | None
    closing: tuple[bool, ...]

    @classmethod
    def of(cls, task: Task, closing_step: bool) -> Objective:
        """The objective of ``task``; ``closing_step`` adds cyclic sequences' closing steps."""
        M = task.smoothness.matrix(task.plant.dof)
        return cls(
            task,
            _matrix(task.Gamma),
            _matrix(0.5 * (M + M.T)),
            tuple(closing_step and s.cyclic for s in task.sequences),
        )


def _matrix(M: np.ndarray) -> torch.Tensor | None:
    """``M`` as a tensor, or ``None`` for the identity: a product with it gives every finite
    value back exactly (up to the sign of a zero), so :func:`_times` skips it."""
    return None if np.array_equal(M, np.eye(len(M))) else torch.as_tensor(M)


def _times(v: torch.Tensor, M: torch.Tensor | None) -> torch.Tensor:
    """``v @ M`` for ``v`` (..., k), ``M`` as :func:`_matrix` gives it."""
    return v if M is None else v @ M


@dataclass(frozen=True)
class Pass:
    """What one teacher-forced pass through sequence ``j`` leaves for eq. (13).

    Attributes:
        q: Inputs ``<p_j | s_i>`` (B, n, P + S).
        h: Hidden activations (B, n, H).
        a: Articulatory net inputs (B, n, dof).
        x: Articulatory units (B, n, dof).
        residual: ``H_i (y*_i - c(x_i))`` (B, n, K), measured on the plant, workspace units.
        mask: The diagonal of ``H_i`` (B, n, K): 1 on the rows in force; ``None`` when every
            row is (``H_i = I``, which multiplies exactly, so is skipped).
    """

    q: torch.Tensor
    h: torch.Tensor
    a: torch.Tensor
    x: torch.Tensor
    residual: np.ndarray
    mask: np.ndarray | None

    @property
    def H(self) -> np.ndarray:
        """The diagonal of ``H_i`` (B, n, K)."""
        return np.ones_like(self.residual) if self.mask is None else self.mask


@dataclass(frozen=True)
class Terms:
    """Eq. (12)-(13) at one pass, per network, before the smoothness weight ``lambda`` is chosen.

    Attributes:
        constraint_descent: The configurational part of ``-dJ/dx_i`` (B, n, dof): the error sent
            back through the Jacobian transpose, the hard constraints' and the criteria's terms.
        temporal_gradient: ``dT/dx_i`` (B, n, dof), the smoothness terms of eq. (13) for steps
            ``i`` and ``i - 1`` (and the posture term).
        configurational: ``E = 1/2 sum_i (|Gamma^(1/2) r_i|^2 + |r_hard,i|^2)`` (B,).
        errors: Each step's error ``sqrt(|r_i|^2 + |r_hard,i|^2)`` (B, n), workspace units.
    """

    constraint_descent: torch.Tensor
    temporal_gradient: torch.Tensor
    configurational: np.ndarray
    errors: np.ndarray

    def descent(self, lam: np.ndarray) -> torch.Tensor:
        """``-dJ/dx_i`` (B, n, dof) with smoothness weight ``lam`` (B,): eq. (13)'s articulatory
        error vectors."""
        return self.constraint_descent - torch.from_numpy(lam[:, None, None]) * self.temporal_gradient


def _groups(step: StepConstraint, y: np.ndarray) -> list[tuple[TargetConstraint, np.ndarray]]:
    """The distinct constraints in force at ``y`` (B, K) with the rows that carry each: a
    :class:`TargetConstraint` is in force at every row; a button resolves to one of a few, row by
    row, so each is applied batched."""
    if isinstance(step, TargetConstraint):
        return [(step, np.arange(len(y)))]
    constraints = [step.resolve(row) for row in y]
    groups: dict[int, list[int]] = {}
    for b, constraint in enumerate(constraints):
        groups.setdefault(id(constraint), []).append(b)
    return [(constraints[rows[0]], np.array(rows)) for rows in groups.values()]


def _apply(groups: list[tuple[TargetConstraint, np.ndarray]], values: np.ndarray, method: str) -> np.ndarray:
    """``constraint.<method>(values[rows])`` for every group, assembled row by row."""
    if len(groups) == 1:
        return getattr(groups[0][0], method)(values)
    out = np.empty_like(values)
    for constraint, rows in groups:
        out[rows] = getattr(constraint, method)(values[rows])
    return out


@dataclass(frozen=True)
class ForcedStates:
    """The teacher-forced states of a sequence whose fed-back values are all known before the
    trial: every step's constraint fixes every target component (``eq``), so the state units
    receive ``y*_i`` whatever the network does, and there is no articulatory feedback.

    Attributes:
        s: The states ``s_1 .. s_n`` (n, S): ``s_1 = <0, 1>``, ``s_{i+1}`` driven by ``y*_i``;
            the same for every network, whose state units share their fixed weights.
        targets: ``y*_i`` (n, K), workspace units.
    """

    s: torch.Tensor
    targets: np.ndarray

    @classmethod
    def of(
        cls, steps: tuple[StepConstraint, ...], dynamics: StateDynamics, start: torch.Tensor | None = None
    ) -> ForcedStates | None:
        """The states of the sequence of ``steps`` under ``dynamics`` from ``start`` (1, S;
        default ``<0, 1>``), or ``None`` when a fed-back value depends on the outputs (a button,
        whose endpoint is chosen at ``y_i``; a don't-care, inequality or range, which feed back
        ``clip(y'_i, lo_i, hi_i)``; articulatory feedback)."""
        if not known_targets(steps, dynamics):
            return None
        targets = np.stack([step.lower for step in steps])
        s = dynamics.initial(1) if start is None else start
        states = []
        for y_star in torch.as_tensor(targets):
            states.append(s)
            s = dynamics.step(s, y_star[None], None)
        return cls(torch.cat(states), targets)


def known_targets(steps: tuple[StepConstraint, ...], dynamics: StateDynamics) -> bool:
    """Whether the state units receive values known before the trial: every step's constraint
    fixes every target component (``eq``) and there is no articulatory feedback."""
    fixed = all(isinstance(step, TargetConstraint) and all(kind == "eq" for kind in step.kinds) for step in steps)
    return fixed and not dynamics.articulatory


def start_state(sequence: Sequence, dynamics: StateDynamics, how: str) -> torch.Tensor | None:
    """The state ``s_1`` (1, S) a trial or recall of ``sequence`` starts from: ``None`` for
    ``<0, 1>`` (``how = "unit"``, or a sequence that is not cyclic); with ``how = "periodic"``
    the start of the state's periodic orbit under teacher forcing
    (:meth:`StateDynamics.periodic` driven by ``y*_1 .. y*_n``), so that every trial of a cyclic
    sequence is one period of the orbit and no transient is learned. That needs targets known
    before the trial (:func:`known_targets`; else a ``ValueError``)."""
    if how == "unit" or not sequence.cyclic:
        return None
    if not known_targets(sequence.steps, dynamics):
        raise ValueError(
            f"start_state='periodic' needs fixed targets (eq) and no articulatory feedback; "
            f"sequence {sequence.name!r} has not"
        )
    return dynamics.periodic(torch.as_tensor(np.stack([step.lower for step in sequence.steps])))


def teacher_forced(
    net: SequentialNet, model: ForwardModel, task: Task, j: int, plan_index: int, forced: ForcedStates | None = None
) -> Pass:
    """Run sequence ``j`` of ``task`` on plan ``plan_index`` with teacher forcing.

    When the fed-back values are known before the trial (:class:`ForcedStates`; ``forced``, or
    found here when not given) the state sequence does not depend on the weights and the pass
    is taken at once (:func:`forced_pass`); otherwise step by step (:func:`stepwise_pass`).
    Both give the same numbers.
    """
    steps = task.sequences[j].steps
    forced = forced or ForcedStates.of(steps, net.dynamics)
    if forced is not None:
        return forced_pass(net, task, plan_index, forced)
    return stepwise_pass(net, model, task, j, plan_index)


def forced_pass(net: SequentialNet, task: Task, plan_index: int, forced: ForcedStates) -> Pass:
    """The teacher-forced pass at known states ``forced.s``: one forward pass over all ``n``
    steps, one plant call on the ``B n`` postures, the error ``H_i (y*_i - c(x_i)) =
    y*_i - c(x_i)`` with ``H_i = I``."""
    p = net.plan(plan_index)
    B, (n, S) = p.shape[0], forced.s.shape
    s = forced.s.expand(B, n, S)
    h, a, x = net.forward(net.plan_drive(p), s)
    y = plant_fk(task.plant)(x.numpy().reshape(B * n, -1)).reshape(B, n, -1)
    return _pass(p, s, h, a, x, forced.targets - y, None)


def stepwise_pass(net: SequentialNet, model: ForwardModel, task: Task, j: int, plan_index: int) -> Pass:
    """The teacher-forced pass step by step: the constraint in force and the fed-back values of
    step ``i`` are found at its outputs, and drive the state ``s_{i+1}``."""
    steps: tuple[StepConstraint, ...] = task.sequences[j].steps
    p = net.plan(plan_index)
    drive = net.plan_drive(p)
    s = net.dynamics.initial(p.shape[0])
    fk = plant_fk(task.plant)
    states, hs, as_, xs, residuals, masks = [], [], [], [], [], []
    for step in steps:
        h, a, x = net.step(drive, s)  # (B, H), (B, dof), (B, dof)
        y = fk(x.numpy())  # (B, K), the real plant
        groups = _groups(step, y)
        residuals.append(_apply(groups, y, "residual"))
        masks.append(_apply(groups, y, "H"))
        # clip(y', lo, hi); a constraint that fixes every component feeds back its targets
        # whatever it clips, so y' is not needed.
        fixed = all(np.all(c.lower == c.upper) for c, _ in groups)
        outputs = y if fixed else model(x[:, None])[:, 0].numpy()
        states.append(s)
        s = net.dynamics.step(s, torch.as_tensor(_apply(groups, outputs, "reference")), x)
        hs.append(h)
        as_.append(a)
        xs.append(x)
    return _pass(
        p,
        torch.stack(states, 1),
        torch.stack(hs, 1),
        torch.stack(as_, 1),
        torch.stack(xs, 1),
        np.stack(residuals, 1),
        np.stack(masks, 1),
    )


def _pass(
    p: torch.Tensor,
    s: torch.Tensor,
    h: torch.Tensor,
    a: torch.Tensor,
    x: torch.Tensor,
    residual: np.ndarray,
    mask: np.ndarray | None,
) -> Pass:
    """The :class:`Pass` of plan ``p`` (B, P) at states ``s`` (B, n, S): the inputs
    ``q_i = <p | s_i>`` and the rest as given."""
    q = torch.cat([p[:, None].expand(-1, s.shape[1], -1), s], dim=-1)
    return Pass(q, h, a, x, residual, mask)


def _hard_terms(task: Task, x: torch.Tensor, trial: int) -> tuple[torch.Tensor | None, np.ndarray | float]:
    """The hard constraints on ``x`` and the criteria at ``x`` (B, n, dof): their descent
    ``sum J_k^T r - g(t) J_k^T (k - k*)`` (B, n, dof) and ``|r_hard|^2`` (B, n); ``None`` and 0
    when the task has neither."""
    if not (task.constraints or task.criteria):
        return None, 0.0
    B, n, D = x.shape
    x = x.reshape(-1, D).numpy()
    descent = np.zeros_like(x)
    squared = np.zeros(len(x))
    for hard in task.constraints:
        r = hard.constraint.residual(hard.function.value(x))  # (N, dim)
        squared += np.sum(r**2, axis=-1)
        descent += np.stack([hard.function.jacobian(row).T @ rn for row, rn in zip(x, r)])
    for criterion in task.criteria:
        gain = criterion.gain(trial)
        k = criterion.function.value(x) - criterion.target  # (N, 1)
        descent -= gain * np.stack([criterion.function.jacobian(row).T @ kn for row, kn in zip(x, k)])
    return torch.as_tensor(descent).reshape(B, n, D), squared.reshape(B, n)


def _domain(task: Task, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor | None]:
    """The smoothness domain ``d(x)`` at ``x`` (B, n, dof) and its elementwise derivative
    ``dd/dx`` (every articulation map acts unit by unit): ``x`` itself and ``None`` (the
    identity) for the articulatory domain, joint coordinates and the articulation's ``dq/dx``
    for the joint domain (the identity for plants without joints)."""
    if task.smoothness.domain != "joint":
        return x, None
    flat = x.reshape(-1, x.shape[-1]).numpy()
    d = torch.as_tensor(task.plant.to_joint(flat)).reshape(x.shape)
    articulation = getattr(task.plant, "articulation", None)
    return d, None if articulation is None else torch.as_tensor(articulation.dq_dx(flat)).reshape(x.shape)


def temporal(objective: Objective, j: int, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """The temporal constraint ``T`` (B,) of sequence ``j`` at ``x`` (B, n, dof) and its gradient
    ``dT/dx`` (B, n, dof): the smoothness terms of eq. (13) for steps ``i`` and ``i - 1``."""
    spec = objective.task.smoothness
    d, slope = _domain(objective.task, x)
    if objective.closing[j] and x.shape[1] > 1:
        diffs = torch.roll(d, -1, 1) - d  # d_i - d_{i-1}, i = 2..n, then d_1 - d_n
        weighted = _times(diffs, objective.W)  # Lambda G (d_i - d_{i-1})
        grad = torch.roll(weighted, 1, 1) - weighted  # the terms at step i, and at i - 1
    else:
        diffs = d[:, 1:] - d[:, :-1]
        weighted = _times(diffs, objective.W)
        grad = functional.pad(weighted, (0, 0, 1, 0)) - functional.pad(weighted, (0, 0, 0, 1))
    value = 0.5 * (diffs * weighted).sum((1, 2))
    if slope is not None:
        grad = grad * slope
    if spec.posture_weight > 0:
        offset = x - torch.as_tensor(spec.posture)
        value = value + spec.posture_weight * offset.pow(2).sum((1, 2))
        grad = grad + 2 * spec.posture_weight * offset
    return value, grad


def terms(
    objective: Objective,
    model: ForwardModel,
    run: Pass,
    j: int,
    trial: int,
    shift: np.ndarray | None = None,
    plant_rows: np.ndarray | None = None,
) -> Terms:
    """Eq. (13)'s pieces at the articulatory units for pass ``run`` of sequence ``j``, with the
    criteria's gains at ``trial``.

    ``shift`` (B, n, K), the refinement's multipliers, moves the targets the error is sent back
    from, ``H (y* + shift - c(x))``; the reported error and ``E`` stay those of the real targets.
    The networks where ``plant_rows`` (B,) is true send it back through the plant's Jacobian
    ``dc/dx`` instead of the model's ``dc'/dx``.
    """
    task = objective.task
    n, D = run.x.shape[1:]
    residual = torch.from_numpy(run.residual)
    H = None if run.mask is None else torch.from_numpy(run.mask)
    weighted = _in_force(H, _times(residual, objective.Gamma))  # H Gamma H (y* - c(x))
    sent = (
        weighted
        if shift is None
        else _in_force(H, _times(residual + _in_force(H, torch.from_numpy(shift)), objective.Gamma))
    )
    descent = model.vjp(run.x, sent)
    if plant_rows is not None and plant_rows.any():
        rows = np.flatnonzero(plant_rows)
        J = task.plant.jacobian(run.x[rows].reshape(-1, D).numpy())
        J = torch.as_tensor(J).reshape(len(rows), n, -1, D)
        descent[rows] = (sent[rows, :, :, None] * J).sum(-2)  # J^T sent, elementwise per row
    hard, squared = _hard_terms(task, run.x, trial)
    if hard is not None:
        descent = descent + hard
    _, grad_T = temporal(objective, j, run.x)
    E = 0.5 * ((residual * weighted).sum((1, 2)).numpy() + (0.0 if hard is None else squared.sum(1)))
    errors = np.sqrt(np.sum(run.residual**2, axis=-1) + squared)
    return Terms(descent, grad_T, E, errors)


def _in_force(H: torch.Tensor | None, v: torch.Tensor) -> torch.Tensor:
    """``H v`` for the diagonal ``H`` of :attr:`Pass.mask` (``None``: the identity)."""
    return v if H is None else H * v


def free_run(
    net: SequentialNet,
    model: ForwardModel,
    task: Task,
    plan_index: int,
    n_steps: int,
    feedback: str,
    state: torch.Tensor | None = None,
    dynamics: StateDynamics | None = None,
) -> np.ndarray:
    """Recall: the network runs by itself for ``n_steps`` from ``state`` (default ``<0, 1>``),
    feeding back its target units' outputs (``feedback="target"``) or the plant's endpoint
    (``"sensed"``); optional ``dynamics`` replace the state units' fixed weights. Returns the
    articulatory units (B, n_steps, dof)."""
    dynamics = dynamics or net.dynamics
    B = net.weights["hidden.weight"].shape[0]
    drive = net.plan_drive(net.plan(plan_index))
    s = dynamics.initial(B) if state is None else state
    fk = plant_fk(task.plant)
    xs = []
    for _ in range(n_steps):
        _, _, x = net.step(drive, s)
        fed = model(x[:, None])[:, 0] if feedback == "target" else torch.as_tensor(fk(x.numpy()))
        s = dynamics.step(s, fed, x)
        xs.append(x)
    return torch.stack(xs, 1).numpy()
