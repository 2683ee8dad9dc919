"""Jacobian-transpose control, step by step: the stiffness-control rule of eq. (8), footnote 10.

Read as a real-time control rule for ``x`` rather than a learning rule for weights (footnote 10),
eq. (8) moves the posture along the transposed Jacobian of the weighted error::

    x <- x + alpha J^T Gamma H (y* - c(x))

``y* - c(x)`` is in workspace units, ``Gamma`` is the task's gain (a stiffness matrix, unit-free
here), ``J = dc/dx`` the plant's Jacobian (workspace units per articulatory unit) and ``alpha``
a step size (articulatory units squared per workspace unit squared). The rows in force come from
:func:`workbench.measure.residuals.step_rows` (free components dropped, inequality rows only while
violated, the task's hard constraints on ``x`` appended with unit gain), so ``d = J_A^T (Gamma H
(y* - c))_A`` on the active rows ``A``: for a diagonal ``Gamma`` that is ``J^T Gamma H (y* - c)``
exactly, and for a full one it is ``J^T H Gamma H (y* - c)``, which does not push a don't-care
row through ``Gamma``'s off-diagonal entries. Each optimality criterion ``k`` adds
``g(t) dk/dx^T (k* - k(x))`` at its scheduled gain ``g(t)``, ``t`` the iteration within the step.
``d`` is minus the gradient of ``E = 1/2 (y* - c)^T H Gamma H (y* - c)`` (plus
``1/2 g |k - k*|^2`` per criterion), so the rule is steepest descent on ``E``.

Each step is warm-started from the previous step's posture (the first from the centre of the
bounds, or a uniform random posture from the seed). Bounds are respected by projection: a unit
at a bound whose component of ``d`` points out of the box is held there, and every update is
clipped to the box.

Step-size rule (``step_rule``):

- ``armijo`` (default): the trial ``alpha`` starts at twice the last accepted one (``alpha`` for
  a step's first iteration) and is halved until the clipped update ``x+`` gives Armijo's
  sufficient decrease ``E(x+) <= E(x) - 1e-4 d . (x+ - x)``. Growing the trial by two lets the
  step follow the local curvature of ``E``, which fixed steps cannot.
- ``fixed``: the literal rule with the given ``alpha``, no line search; it converges only when
  ``alpha < 2 / lambda_max(J^T Gamma J)`` along the way.

A step ends when its error is within ``tolerance``, when no trial step decreases ``E`` (a
stationary point: a local minimum, or a target out of reach with the bounds), or after
``max_iterations``. Like the pseudoinverse it has no memory of later steps, so the trajectory is
only as smooth as warm starts make it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from workbench.interface.parameters import check_stepwise
from workbench.interface.stepwise import StepwiseMethod
from workbench.measure.residuals import StepRows, step_rows
from workbench.model.constraints import StepConstraint
from workbench.model.task import Task

ARMIJO = 1e-4  # sufficient-decrease constant c1
GROWTH = 2.0  # factor the trial step grows by between iterations
HALVINGS = 40  # halvings of the trial step before the step is declared stationary


@dataclass(frozen=True)
class JacobianTransposeParams:
    """Parameters of :class:`JacobianTranspose`.

    Attributes:
        alpha: Step size ``alpha`` > 0: the fixed step, or the first trial of the line search.
        step_rule: ``armijo`` (adaptive, backtracking) or ``fixed``.
        max_iterations: Iterations per step, >= 1.
        tolerance: Stop a step when its error is within this, workspace units, > 0.
        start: First posture of each sequence: the centre of the bounds, or uniform random
            within them from the seed.
    """

    alpha: float = 1.0
    step_rule: Literal["armijo", "fixed"] = "armijo"
    max_iterations: int = 2000
    tolerance: float = 1e-6
    start: Literal["center", "random"] = "center"

    def __post_init__(self) -> None:
        if not (np.isfinite(self.alpha) and self.alpha > 0):
            raise ValueError(f"alpha must be a finite number > 0, got {self.alpha}")
        if self.step_rule not in ("armijo", "fixed"):
            raise ValueError(f"step_rule must be 'armijo' or 'fixed', got {self.step_rule!r}")
        check_stepwise(self)


@dataclass(frozen=True)
class Descent:
    """``E`` and its descent direction ``d = -dE/dx`` at one posture, for one iteration."""

    error: float  # the step's configurational error |H (y* - c(x))| with the hard rows
    energy: float  # E
    direction: np.ndarray  # d, (dof,)


def descent(task: Task, rows: StepRows, x: np.ndarray, iteration: int) -> Descent:
    """``E`` and ``d = J^T Gamma H (y* - c(x))`` (plus the criteria's pulls) at ``x``, from the
    step's rows (:func:`workbench.measure.residuals.step_rows`)."""
    now = rows.residual(x)
    energy = 0.5 * float(now.residual @ now.weighted)
    direction = now.jacobian.T @ now.weighted
    for criterion in task.criteria:
        gain = criterion.gain(iteration)
        k = criterion.function.value(x) - criterion.target
        energy += 0.5 * gain * float(k @ k)
        direction = direction - gain * criterion.function.jacobian(x).T @ k
    return Descent(now.error, energy, direction)


class JacobianTranspose(StepwiseMethod):
    """Per-step stiffness control x <- x + alpha J^T Gamma H (y* - c(x)) within the bounds (eq. 8)."""

    Params = JacobianTransposeParams

    def solve_step(self, task: Task, step: StepConstraint, x_prev: np.ndarray) -> list[np.ndarray]:
        """Jacobian-transpose iterations for one step from ``x_prev``; the postures after each."""
        p, lower, upper = self.params, task.plant.lower, task.plant.upper
        rows, alpha = step_rows(task, step), p.alpha

        def update(x: np.ndarray, iteration: int) -> np.ndarray | None:
            nonlocal alpha
            now = descent(task, rows, x, iteration)
            d = now.direction
            d = np.where(((x <= lower) & (d < 0)) | ((x >= upper) & (d > 0)), 0.0, d)
            if now.error <= p.tolerance or not d.any():  # met, or held at the bounds
                return None
            if p.step_rule == "fixed":
                return np.clip(x + alpha * d, lower, upper)
            trial = GROWTH * alpha if iteration else alpha
            accepted = self._line_search(task, rows, x, d, now.energy, trial, iteration)
            x, alpha = accepted or (None, alpha)  # None: no step decreases E, a stationary point
            return x

        return self.iterate(x_prev, update)

    @staticmethod
    def _line_search(
        task: Task, rows: StepRows, x: np.ndarray, d: np.ndarray, energy: float, alpha: float, iteration: int
    ) -> tuple[np.ndarray, float] | None:
        """The clipped ``x + alpha d`` with the largest ``alpha / 2^j`` that gives Armijo's
        sufficient decrease of ``E`` (criteria at iteration ``iteration``'s gains), with that
        ``alpha``; ``None`` if none does."""
        lower, upper = task.plant.lower, task.plant.upper
        for _ in range(HALVINGS):
            candidate = np.clip(x + alpha * d, lower, upper)
            moved = candidate - x
            if not moved.any():
                return None
            if descent(task, rows, candidate, iteration).energy <= energy - ARMIJO * float(d @ moved):
                return candidate, alpha
            alpha *= 0.5
        return None
