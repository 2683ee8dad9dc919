"""Eq. (13): the articulatory error vectors one learning trial sends back, and the terms added to it.

**Sign convention** (the only one in the learner): every vector here is a *descent* direction at
the articulatory units, ``delta x_i = -dJ/dx_i``, so that
:meth:`~methods.sequential_network.network.SequentialNet.gradient` gives
``grad_w J = -sum_i (dx_i/dw)^T delta x_i`` and the optimiser steps against it.

Eq. (13) read at the articulatory units (:func:`eq13`)::

    delta x_i = (dy_i/dx_i)^T Gamma H_i (y*_i - c(x_i))                configurational
                + lambda [Lambda G (x_{i+1} - x_i) - Lambda G (x_i - x_{i-1})]   temporal

``dy_i/dx_i`` is the frozen forward model's Jacobian (eq. 13 runs the error through the model,
"Nonlinear constraints"); the first bracket term comes from the paper's last sum (the step
``x_{i+1} - x_i`` seen from ``x_i`` as its ``x_{i-1}``), the second from the middle one. At the
ends a term whose step does not exist is dropped: ``x_1`` has only ``Lambda G (x_2 - x_1)``,
``x_n`` only ``-Lambda G (x_n - x_{n-1})`` (unless the closing step joins them). As this text of
the paper prints the middle sum, its smoothness term carries the sign of the error term,
``+ lambda Lambda G (x_i - x_{i-1})`` inside ``-(dx_i/dw) (...)``, and so does the sentence after
it; differentiating eq. (12) gives the opposite sign, as eq. (11) has it for the smoothness term
alone (``x_{i-1} - x_i`` at step ``i``), and that is what is computed here (the tests check it
against Torch's autograd of eq. 12 and finite differences).

The departures and extensions, each a named term (all off in the paper's setting but the first,
which is the paper's own for a diagonal ``Gamma``):

- :meth:`Objective.weighted`: the error weighted as ``H_i Gamma H_i (y*_i - c(x_i))``, equal to
  eq. (13)'s ``Gamma H_i (y*_i - c(x_i))`` for a diagonal ``Gamma``; with a full one a
  don't-care receives no error through ``Gamma``'s off-diagonal terms;

- :func:`shifted_error`: the refinement's multipliers ``mu_i`` move the targets the error is sent
  back from, ``H_i (y*_i + mu_i - c(x_i))``;
- :func:`sent_through_jacobian`: networks may send the error back through the plant's Jacobian
  ``dc/dx`` instead of the model's;
- :func:`hard_constraint_descent`, :func:`criteria_descent`: constraints on ``x`` and optimality
  criteria add their own descents to the configurational term;
- in the temporal term (:func:`workbench.model.temporal.temporal_descent`): the joint domain ``d(x)``
  and the canonical-posture term ``gamma sum_i |x_i - x0|^2`` are the paper's proposals ("Other
  temporal constraints"); ours are the closing step ``x_1 - x_n`` of a cyclic sequence, the
  posture term weighted by ``lambda`` as well (``lambda gamma``, so that it fades with
  ``lambda``), and one ``G`` for every step where the paper has ``G_i``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from methods.sequential_network.forward_model import ForwardModel
from methods.sequential_network.trial import Pass
from workbench.model.task import Task
from workbench.model.temporal import temporal_descent


def eq13(configurational: torch.Tensor, lam: np.ndarray, temporal: torch.Tensor) -> torch.Tensor:
    """Eq. (13): ``delta x_i = configurational_i + lambda temporal_i`` (B, n, dof), per network
    ``lambda`` (B,); ``configurational`` is ``(dy/dx)^T H Gamma H (y* - c(x))`` and ``temporal``
    the bracket ``Lambda G (x_{i+1} - x_i) - Lambda G (x_i - x_{i-1})``, both descents."""
    return configurational + torch.from_numpy(lam[:, None, None]) * temporal


@dataclass(frozen=True)
class Objective:
    """The weights of eq. (12) for one task.

    Attributes:
        task: The task.
        Gamma: ``Gamma`` (K, K), or ``None`` for the identity (which multiplies every finite value
            exactly, so is skipped).
        closing: Per sequence, whether the closing step ``x_1 - x_n`` is in the temporal term.
    """

    task: Task
    Gamma: torch.Tensor | None
    closing: tuple[bool, ...]

    @classmethod
    def of(cls, task: Task, closing_step: bool) -> Objective:
        """The objective of ``task``; ``closing_step`` adds cyclic sequences' closing steps."""
        identity = np.array_equal(task.Gamma, np.eye(len(task.Gamma)))
        return cls(
            task,
            None if identity else torch.as_tensor(task.Gamma),
            tuple(closing_step and s.cyclic for s in task.sequences),
        )

    def weighted(self, error: torch.Tensor, H: torch.Tensor | None) -> torch.Tensor:
        """``H Gamma e`` for errors ``e`` (B, n, K) and the diagonal ``H`` (``None``: all rows in
        force): the weighted error, which for the masked ``e = H (y* - c)`` is the descent of
        ``1/2 |H (y* - c)|^2_Gamma`` with respect to ``c`` (a full ``Gamma`` sends no error to a
        don't-care)."""
        product = error if self.Gamma is None else error @ self.Gamma
        return product if H is None else H * product


@dataclass(frozen=True)
class Terms:
    """Eq. (13)'s two terms at one pass, per network, before ``lambda`` is chosen (the paper's
    ``lambda = kappa E`` needs the trial's ``E`` first).

    Attributes:
        configurational: ``(dy/dx)^T H Gamma H (y* - c(x))`` (B, n, dof), with the extensions'
            configurational terms added.
        temporal: The smoothness bracket of eq. (13) (B, n, dof), ``-dI/dx`` (with the
            extensions' temporal terms).
        E: ``E = 1/2 sum_i (|Gamma^(1/2) H (y* - c)|^2 + |r_hard,i|^2)`` (B,), the trial's
            configurational error.
        errors: Each step's error ``sqrt(|H (y* - c)|^2 + |r_hard,i|^2)`` (B, n), in workspace
            units (and the hard constraints' own units), as :func:`workbench.measure.metrics.step_errors`.
    """

    configurational: torch.Tensor
    temporal: torch.Tensor
    E: np.ndarray
    errors: np.ndarray

    def articulatory_errors(self, lam: np.ndarray) -> torch.Tensor:
        """Eq. (13) with smoothness weight ``lam`` (B,): the ``delta x_i`` (B, n, dof)."""
        return eq13(self.configurational, lam, self.temporal)


def terms(
    objective: Objective,
    model: ForwardModel,
    run: Pass,
    j: int,
    trial: int,
    shift: np.ndarray | None = None,
    plant_rows: np.ndarray | None = None,
) -> Terms:
    """Eq. (13)'s terms for pass ``run`` of sequence ``j``, the criteria's gains at ``trial``.

    ``shift`` (B, n, K), the refinement's multipliers, moves the targets the error is sent back
    from (:func:`shifted_error`); the reported error and ``E`` stay those of the real targets.
    The networks where ``plant_rows`` (B,) is true send it back through the plant's Jacobian.
    """
    task = objective.task
    residual = torch.from_numpy(run.residual)  # H (y* - c(x)), measured on the plant
    H = None if run.mask is None else torch.from_numpy(run.mask)
    weighted = objective.weighted(residual, H)  # Gamma H (y* - c(x))
    sent = weighted if shift is None else objective.weighted(shifted_error(residual, H, shift), H)
    configurational = sent_through_jacobian(model, task, run.x, sent, plant_rows)
    squared = np.zeros(run.residual.shape[:2])  # |r_hard|^2 (B, n)
    if task.constraints:
        hard, squared = hard_constraint_descent(task, run.x)
        configurational = configurational + hard
    if task.criteria:
        configurational = configurational + criteria_descent(task, run.x, trial)
    temporal = torch.from_numpy(temporal_descent(task, run.x.numpy(), objective.closing[j]))
    E = 0.5 * ((residual * weighted).sum((1, 2)).numpy() + squared.sum(1))
    errors = np.sqrt(np.sum(run.residual**2, axis=-1) + squared)
    return Terms(configurational, temporal, E, errors)


def shifted_error(residual: torch.Tensor, H: torch.Tensor | None, shift: np.ndarray) -> torch.Tensor:
    """The multipliers' extension: the error ``H (y* + mu - c(x))`` from targets shifted by
    ``mu = shift`` (B, n, K), for ``residual = H (y* - c(x))``."""
    mu = torch.from_numpy(shift)
    return residual + (mu if H is None else H * mu)


def sent_through_jacobian(
    model: ForwardModel, task: Task, x: torch.Tensor, sent: torch.Tensor, plant_rows: np.ndarray | None
) -> torch.Tensor:
    """``(dy/dx)^T sent`` (B, n, dof) at ``x`` (B, n, dof): through the model's Jacobian
    ``dc'/dx`` (eq. 13), or, for the networks where ``plant_rows`` (B,) is true (an extension),
    the plant's ``dc/dx``."""
    descent = model.vjp(x, sent)
    if plant_rows is not None and plant_rows.any():
        rows = np.flatnonzero(plant_rows)
        n, D = x.shape[1:]
        J = torch.as_tensor(task.plant.jacobian(x[rows].reshape(-1, D).numpy())).reshape(len(rows), n, -1, D)
        descent[rows] = (sent[rows, :, :, None] * J).sum(-2)  # J^T sent, elementwise per row
    return descent


def hard_constraint_descent(task: Task, x: torch.Tensor) -> tuple[torch.Tensor, np.ndarray]:
    """The hard constraints on ``x`` (B, n, dof), an extension: their descent
    ``sum_k J_k^T r_k`` (B, n, dof) for the masked residuals ``r_k = H_k (r*_k - f_k(x))``, and
    ``|r_hard|^2`` (B, n)."""
    B, n, D = x.shape
    flat = x.reshape(-1, D).numpy()
    descent = np.zeros_like(flat)
    squared = np.zeros(len(flat))
    for hard in task.constraints:
        r = hard.constraint.residual(hard.function.values(flat))  # (N, dim)
        squared += np.sum(r**2, axis=-1)
        descent += np.stack([J.T @ rn for J, rn in zip(hard.function.jacobians(flat), r)])
    return torch.as_tensor(descent).reshape(B, n, D), squared.reshape(B, n)


def criteria_descent(task: Task, x: torch.Tensor, trial: int) -> torch.Tensor:
    """The optimality criteria at ``x`` (B, n, dof), an extension: ``-sum_c g_c(t) J_c^T (k_c(x)
    - k*_c)`` (B, n, dof), each criterion's gain at ``trial``."""
    B, n, D = x.shape
    flat = x.reshape(-1, D).numpy()
    descent = np.zeros_like(flat)
    for criterion in task.criteria:
        k = criterion.function.values(flat) - criterion.target  # (N, 1)
        slopes = np.stack([J.T @ kn for J, kn in zip(criterion.function.jacobians(flat), k)])  # J_c^T (k - k*)
        descent -= criterion.gain(trial) * slopes
    return torch.as_tensor(descent).reshape(B, n, D)
