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

from workbench.method import HistoryRecord, Method, Solution
from workbench.metrics import smoothness, step_errors
from workbench.registry import register
from workbench.residuals import step_error, step_residual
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


def start_posture(task: Task, start: str, rng: np.random.Generator) -> np.ndarray:
    """The first posture: the centre of the articulatory bounds, or uniform within them
    (unbounded units start at 0)."""
    lower, upper = task.plant.lower, task.plant.upper
    bounded = np.isfinite(lower) & np.isfinite(upper)
    x = np.where(bounded, 0.5 * (lower + upper), 0.0)
    if start == "random":
        x = np.where(bounded, rng.uniform(np.where(bounded, lower, 0), np.where(bounded, upper, 0)), x)
    return np.clip(x, lower, upper)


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
        rng = np.random.default_rng(seed)
        p = self.params
        paths: list[list[list[np.ndarray]]] = []  # per sequence, per step: x after each iteration
        for sequence in task.sequences:
            x = start_posture(task, p.start, rng)
            steps = []
            for step in sequence.steps:
                path = self._solve_step(task, step, x)
                steps.append(path)
                x = path[-1]
            paths.append(steps)
        return Solution(
            x=[np.stack([path[-1] for path in steps]) for steps in paths],
            history=self._history(task, paths),
        )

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

    @staticmethod
    def _history(task: Task, paths) -> list[HistoryRecord]:
        """Record ``k``: every step's posture after ``k`` of its Newton iterations."""
        longest = max(len(path) for steps in paths for path in steps)
        history = []
        for k in range(longest):
            xs = [np.stack([path[min(k, len(path) - 1)] for path in steps]) for steps in paths]
            error = max(step_errors(task, s, x).max() for s, x in zip(task.sequences, xs))
            history.append(HistoryRecord(k + 1, float(error), smoothness(xs, task.sequences)))
        return history
