"""Jacobian-pseudoinverse inverse kinematics, step by step: the classical per-step baseline.

For each step ``i`` of a sequence, warm-started from step ``i-1``'s posture, Newton iterations on
the rows in force (:func:`workbench.residuals.step_residual`: free components dropped,
inequality rows only while violated)::

    x <- x + J_A^+ Gamma H (y* - c(x)) + (I - J_A^+ J_A) z

``J_A`` is the Jacobian of the active rows restricted to the units not clamped at a bound, ``J^+``
its Moore-Penrose pseudoinverse (or the damped least-squares inverse
``J^T (J J^T + damping^2 I)^-1``), and ``z`` an optional null-space pull
``nullspace_gain * (x_{i-1} - x)`` towards the previous posture, minus the gradients of the
task's optimality criteria at their scheduled gains. Bounds are kept by clamping: a unit the step
would push past its bound is fixed there and the step is recomputed without it. A backtracking
line search halves the step until the error does not grow.

The per-step problem has no memory of the steps after it, so the trajectory is smooth only as far
as warm starts and the null-space pull make it; ``trajopt`` gives the smoothest one.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from workbench.method import Method, Solution
from workbench.registry import register
from workbench.residuals import step_error, step_residual
from workbench.stepwise import solve_stepwise
from workbench.task import Task


@dataclass(frozen=True)
class PseudoinverseParams:
    """Parameters of :class:`Pseudoinverse`.

    Attributes:
        max_iterations: Newton iterations per step, >= 1.
        tolerance: Stop a step when its error is below this, workspace units.
        damping: Damped-least-squares factor (0: the plain pseudoinverse).
        nullspace_gain: Gain of the null-space pull to the previous posture, in [0, 1].
        start: First posture of each sequence: the centre of the bounds, or uniform random
            within them from the seed.
    """

    max_iterations: int = 100
    tolerance: float = 1e-9
    damping: float = 0.0
    nullspace_gain: float = 0.0
    start: Literal["center", "random"] = "center"

    def __post_init__(self) -> None:
        if self.max_iterations < 1:
            raise ValueError(f"max_iterations must be >= 1, got {self.max_iterations}")
        if not self.tolerance > 0:
            raise ValueError(f"tolerance must be > 0, got {self.tolerance}")
        if not self.damping >= 0:
            raise ValueError(f"damping must be >= 0, got {self.damping}")
        if not 0 <= self.nullspace_gain <= 1:
            raise ValueError(f"nullspace_gain must be in [0, 1], got {self.nullspace_gain}")
        if self.start not in ("center", "random"):
            raise ValueError(f"start must be 'center' or 'random', got {self.start!r}")


def _inverse(J: np.ndarray, damping: float) -> np.ndarray:
    """``J^+`` or ``J^T (J J^T + damping^2 I)^-1``; shape ``(n, m)`` for ``J`` ``(m, n)``."""
    if damping == 0:
        return np.linalg.pinv(J, rcond=1e-10)
    return J.T @ np.linalg.solve(J @ J.T + damping**2 * np.eye(J.shape[0]), np.eye(J.shape[0]))


@register("pseudoinverse")
class Pseudoinverse(Method):
    """Per-step Newton IK on the masked constraint rows with the Jacobian pseudoinverse."""

    Params = PseudoinverseParams

    def solve(self, task: Task, seed: int) -> Solution:
        return solve_stepwise(task, seed, self.params.start, self._solve_step)

    def _solve_step(self, task: Task, step, x_prev: np.ndarray) -> list[np.ndarray]:
        """Newton iterations for one step from ``x_prev``; the postures after each iteration."""
        p = self.params
        lower, upper = task.plant.lower, task.plant.upper
        x = x_prev.copy()
        path = []
        for iteration in range(p.max_iterations):
            now = step_residual(task, step, x)
            if now.error <= p.tolerance:
                break
            pull = p.nullspace_gain * (x_prev - x)
            for criterion in task.criteria:
                k = criterion.function.value(x) - criterion.target
                pull = pull - criterion.gain(iteration) * criterion.function.jacobian(x).T @ k
            dx = self._clamped_step(now.jacobian, now.weighted, pull, x, lower, upper)
            x_next = self._line_search(task, step, x, dx, now.error, lower, upper)
            if np.array_equal(x_next, x):
                break  # no step reduces the error: a local minimum or a clamped, unreachable target
            x = x_next
            path.append(x)
        return path or [x]

    def _clamped_step(self, J, e, pull, x, lower, upper) -> np.ndarray:
        """The Newton step with units that would leave their bounds clamped out of ``J``."""
        free = np.ones(x.shape[0], dtype=bool)
        dx = np.zeros_like(x)
        for _ in range(x.shape[0] + 1):
            Jf = J[:, free]
            inverse = _inverse(Jf, self.params.damping)  # (n_free, m)
            dx = np.zeros_like(x)
            dx[free] = inverse @ e + (np.eye(free.sum()) - inverse @ Jf) @ pull[free]
            target = x + dx
            leaving = free & ((target < lower) | (target > upper))
            if not leaving.any():
                break
            free &= ~leaving
            if not free.any():
                break
        return np.clip(x + dx, lower, upper) - x

    @staticmethod
    def _line_search(task, step, x, dx, error, lower, upper, halvings: int = 12) -> np.ndarray:
        """``x + t dx`` with the largest ``t = 2^-j`` that does not increase the step error."""
        t = 1.0
        for _ in range(halvings):
            candidate = np.clip(x + t * dx, lower, upper)
            if step_error(task, step, candidate) <= error:
                return candidate
            t *= 0.5
        return x
