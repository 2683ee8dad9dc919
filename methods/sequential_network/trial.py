"""The passes of a learning trial and of a free run (recall) of ``B`` sequential networks.

A learning trial on sequence ``j`` ("Simulations"): the plan ``p_j`` is clamped, the state
started at ``<0, 1>`` (or, with ``start_state = "periodic"``, on its periodic orbit:
:func:`start_state`), and at every step ``i`` activation passes forward to the articulatory
units ``x_i``, to the real plant ``y_i = c(x_i)`` and to the model's target units
``y'_i = c'(x_i)``. The step's constraint in force is chosen at ``y_i``
(``step.resolve(y_i)``: for a button, the endpoint nearest to it, again at every step) and gives
the masked error ``H_i (y*_i - c(x_i)) = step.residual(y_i)``. Then the state units receive the
*teacher-forced* target values (footnote 19): the constraint's interval applied to the target
units' outputs, ``clip(y'_i, lo_i, hi_i)``, which is the external target ``y*_i`` on an ``eq``
component, the actual output on a don't-care, and on an inequality or range the actual output
where it is met and the violated bound where it is not.

What the pass leaves (:class:`Pass`) is what eq. (13) needs
(:mod:`methods.sequential_network.eq13`). The gradient is that of eq. (12) with the state inputs
``s_i`` held fixed (the plan part of ``q_i`` follows learned plan weights). Under teacher forcing
the fed-back values on ``eq`` components are the external targets, so on tasks of equalities the
inputs do not depend on the weights at all and the gradient is exact; where actual outputs are
fed back (don't-cares, met inequalities, articulatory feedback) their dependence on the weights
is not followed back through time, as in the paper's one-step backpropagation.

Two ways to run a pass, chosen in one place (:func:`teacher_forced`), with the same numbers bit
for bit (``tests/test_sequential_network.py``): when every step's constraint fixes every target
component (all ``eq``, no buttons) and there is no articulatory feedback, the state units receive
``y*_i`` whatever the weights are, so the states are known before the trial
(:class:`ForcedStates`, computed once per sequence) and the whole pass is one batched forward over
the ``n`` steps and one plant call (:func:`forced_pass`, the fast path); otherwise the fed-back
values depend on the outputs and the pass goes step by step (:func:`stepwise_pass`, the general
path).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from methods.sequential_network.forward_model import ForwardModel, plant_fk
from methods.sequential_network.network import SequentialNet, StateDynamics
from workbench.model.constraints import StepConstraint, TargetConstraint
from workbench.model.task import Sequence, Task


@dataclass(frozen=True)
class Pass:
    """What one teacher-forced pass through sequence ``j`` leaves for eq. (13).

    Attributes:
        q: Inputs ``<p_j | s_i>`` (B, n, P + S).
        h: Hidden activations (B, n, H).
        a: Articulatory net inputs (B, n, dof).
        x: Articulatory units (B, n, dof).
        y: The plant's outputs ``c(x_i)`` (B, n, K), workspace units.
        residual: ``H_i (y*_i - c(x_i))`` (B, n, K), measured on the plant, workspace units.
        mask: The diagonal of ``H_i`` (B, n, K): 1 on the rows in force; ``None`` when every
            row is (``H_i = I``, which multiplies exactly, so is skipped).
    """

    q: torch.Tensor
    h: torch.Tensor
    a: torch.Tensor
    x: torch.Tensor
    y: np.ndarray
    residual: np.ndarray
    mask: np.ndarray | None

    @property
    def H(self) -> np.ndarray:
        """The diagonal of ``H_i`` (B, n, K)."""
        return np.ones_like(self.residual) if self.mask is None else self.mask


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
    return _pass(p, s, h, a, x, y, forced.targets - y, None)


def stepwise_pass(net: SequentialNet, model: ForwardModel, task: Task, j: int, plan_index: int) -> Pass:
    """The teacher-forced pass step by step: the constraint in force and the fed-back values of
    step ``i`` are found at its outputs, and drive the state ``s_{i+1}``."""
    steps: tuple[StepConstraint, ...] = task.sequences[j].steps
    p = net.plan(plan_index)
    drive = net.plan_drive(p)
    s = net.dynamics.initial(p.shape[0])
    fk = plant_fk(task.plant)
    states, hs, as_, xs, ys, residuals, masks = [], [], [], [], [], [], []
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
        ys.append(y)
    return _pass(
        p,
        torch.stack(states, 1),
        torch.stack(hs, 1),
        torch.stack(as_, 1),
        torch.stack(xs, 1),
        np.stack(ys, 1),
        np.stack(residuals, 1),
        np.stack(masks, 1),
    )


def _pass(
    p: torch.Tensor,
    s: torch.Tensor,
    h: torch.Tensor,
    a: torch.Tensor,
    x: torch.Tensor,
    y: np.ndarray,
    residual: np.ndarray,
    mask: np.ndarray | None,
) -> Pass:
    """The :class:`Pass` of plan ``p`` (B, P) at states ``s`` (B, n, S): the inputs
    ``q_i = <p | s_i>`` and the rest as given."""
    q = torch.cat([p[:, None].expand(-1, s.shape[1], -1), s], dim=-1)
    return Pass(q, h, a, x, y, residual, mask)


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
