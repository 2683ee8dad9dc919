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

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from workbench.model.constraints import StepConstraint, TargetConstraint
from workbench.model.plants import capabilities
from workbench.model.task import Task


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
    return StepResidual(residual, np.concatenate(weights), np.vstack(jacobians), float(np.linalg.norm(residual)))


def step_error(task: Task, step: StepConstraint, x: np.ndarray) -> float:
    """The step's configurational error at ``x`` (as :func:`step_residual`, without Jacobians)."""
    y = task.plant.fk(x)
    squared = float(np.sum(step.resolve(y).residual(y) ** 2))
    for hard in task.constraints:
        squared += float(np.sum(hard.constraint.residual(hard.function.value(x)) ** 2))
    return float(np.sqrt(squared))


class StepRows(Protocol):
    """:func:`step_residual` and :func:`step_error` of one step of a task, as one object."""

    def residual(self, x: np.ndarray) -> StepResidual:
        """The active rows at ``x``, as :func:`step_residual`."""

    def error(self, x: np.ndarray) -> float:
        """The step's configurational error at ``x``, as :func:`step_error`."""


@dataclass(frozen=True)
class GeneralRows:
    """:class:`StepRows` of any step of any task: :func:`step_residual` and :func:`step_error`."""

    task: Task
    step: StepConstraint

    def residual(self, x: np.ndarray) -> StepResidual:
        return step_residual(self.task, self.step, x)

    def error(self, x: np.ndarray) -> float:
        return step_error(self.task, self.step, x)


class EqualityRows:
    """:class:`StepRows` of a step whose components are all ``eq``, with no hard constraints and
    identity ``Gamma``, on a plant that declares ``fk_jacobian`` (see :func:`step_rows`): every row
    is in force, so the residual is ``y* - c(x)``, from one ``fk_jacobian`` pass (unchecked: a
    solver's iterates are finite and within the bounds). Equal to :class:`GeneralRows` bit for
    bit, errors included (a norm in :meth:`residual`, the square root of a sum of squares in
    :meth:`error`, as :func:`step_residual` and :func:`step_error` compute them).

    :meth:`error` evaluates the Jacobian too and keeps it, with a copy of ``x``, so that
    :meth:`residual` at the same posture (the line search's accepted point) costs nothing. The
    posture is compared by value, not by identity: an array changed in place since is evaluated
    afresh.

    Args:
        fk_jacobian: The plant's ``x -> (y, dy/dx)`` (:class:`workbench.model.plants.Capabilities`).
        target: The step's target ``y*`` (target_dim,).
    """

    def __init__(self, fk_jacobian: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]], target: np.ndarray) -> None:
        self._fk_jacobian = fk_jacobian
        self.target = target
        """The step's target ``y*`` (target_dim,)."""
        self._at: np.ndarray | None = None
        self._now: StepResidual | None = None

    def residual(self, x: np.ndarray) -> StepResidual:
        if self._at is None or not np.array_equal(x, self._at):
            self.error(x)
        return self._now

    def error(self, x: np.ndarray) -> float:
        y, J = self._fk_jacobian(x)
        r = self.target - y
        self._at, self._now = np.array(x, dtype=float), StepResidual(r, r, J, math.sqrt(r @ r))  # = np.linalg.norm(r)
        return math.sqrt((r * r).sum())


def step_rows(task: Task, step: StepConstraint) -> StepRows:
    """The rows of ``step``: the one place that picks the fast path.

    :class:`EqualityRows` where they apply (a plant that declares ``fk_jacobian``, a target
    constraint of ``eq`` components only, no hard constraints, identity ``Gamma``), else
    :class:`GeneralRows`. The two are equal bit for bit where both apply
    (``tests/test_fast_paths.py`` holds them so on the paper's one- and two-armed manipulators).
    """
    fk_jacobian = capabilities(task.plant).fk_jacobian
    common = (
        fk_jacobian is not None
        and isinstance(step, TargetConstraint)
        and all(kind == "eq" for kind in step.kinds)
        and not task.constraints
        and (task.gain is None or np.array_equal(task.gain, np.eye(task.plant.target_dim)))
    )
    return EqualityRows(fk_jacobian, step.lower) if common else GeneralRows(task, step)
