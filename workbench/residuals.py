"""The per-step masked residual that per-step solvers work on (eqs. 8 and 10).

At a posture ``x`` a step's configurational constraints reduce to the rows that are in force:
``eq`` rows and violated inequality and range rows of the plant's constraint ``H (y* - c(x))``,
then those of the task's hard constraints on ``x``. Don't-cares and met inequalities drop out.
:func:`step_residual` returns those rows with their Jacobian, so that every per-step method
(pseudoinverse, Jacobian transpose) reads the task the same way.

With a non-diagonal ``Gamma`` the rows kept are those of ``Gamma H (y* - c(x))`` where ``H`` is
1, so a don't-care component never moves the posture through ``Gamma``'s off-diagonal terms:
``J_A^T (Gamma r)_A`` is then the gradient of ``1/2 r^T Gamma r`` restricted to the rows in force,
which equals the paper's literal ``J^T Gamma H (y* - c(x))`` whenever ``Gamma`` is diagonal.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from workbench.constraints import StepConstraint
from workbench.task import Task


@dataclass(frozen=True)
class StepResidual:
    """The active rows at one posture.

    Attributes:
        residual: ``H (y* - c(x))`` on the active rows, then the hard constraints' rows, ``(m,)``.
        weighted: The same with the plant rows multiplied by ``Gamma`` (``Gamma H (y* - c(x))``).
        jacobian: d(constraint functions)/dx on those rows, ``(m, dof)``.
        error: Euclidean norm of the full residual (the step's configurational error).
    """

    residual: np.ndarray
    weighted: np.ndarray
    jacobian: np.ndarray
    error: float


def step_residual(task: Task, step: StepConstraint, x: np.ndarray) -> StepResidual:
    """The active rows of ``step`` and of the task's constraints on ``x`` at posture ``x``."""
    y = task.plant.fk(x)
    constraint = step.resolve(y)
    r = constraint.residual(y)  # (k,) zero where met or free
    rows = constraint.H(y) > 0
    weighted = task.Gamma @ r
    residuals, weights, jacobians = [r[rows]], [weighted[rows]], [task.plant.jacobian(x)[rows]]
    for hard in task.constraints:
        values = hard.function.value(x)
        r_hard = hard.constraint.residual(values)
        active = hard.constraint.H(values) > 0
        residuals.append(r_hard[active])
        weights.append(r_hard[active])
        jacobians.append(hard.function.jacobian(x)[active])
    residual = np.concatenate(residuals)
    return StepResidual(residual, np.concatenate(weights), np.vstack(jacobians),
                        float(np.linalg.norm(residual)))


def step_error(task: Task, step: StepConstraint, x: np.ndarray) -> float:
    """The step's configurational error at ``x`` (as :func:`step_residual`, without Jacobians)."""
    y = task.plant.fk(x)
    squared = float(np.sum(step.resolve(y).residual(y) ** 2))
    for hard in task.constraints:
        squared += float(np.sum(hard.constraint.residual(hard.function.value(x)) ** 2))
    return float(np.sqrt(squared))
