"""A complete small method: damped-least-squares IK, added through the method interface.

This file is the example of the "Add a method" guide (docs/adding-a-method.md). It is not part of the package: load
it with ``workbench --load examples/damped_least_squares.py solve cyclic-square
damped-least-squares``, or ship it in your own package under the entry-point group
``workbench.methods``. The test suite runs it through ``workbench solve`` and the conformance
checks, so the guide cannot rot.

Per step, warm-started from the previous step's posture (Wampler 1986; Nakamura & Hanafusa
1986)::

    x <- clip(x + J^T (J J^T + damping^2 I)^-1 Gamma H (y* - c(x)), lower, upper)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from workbench import StepwiseMethod, Task, register
from workbench.measure.residuals import step_residual


@dataclass(frozen=True)
class DampedLeastSquaresParams:
    """Attributes:
    damping: The damping factor, > 0 (larger: slower but safer near singularities).
    iterations: Iterations per step.
    """

    damping: float = 0.05
    iterations: int = 200

    def __post_init__(self) -> None:
        if not self.damping > 0:
            raise ValueError(f"damping must be > 0, got {self.damping}")


@register("damped-least-squares")
class DampedLeastSquares(StepwiseMethod):
    """Damped-least-squares IK per step, warm-started: the guide's example method."""

    Params = DampedLeastSquaresParams

    def solve_step(self, task: Task, step, x: np.ndarray) -> list[np.ndarray]:
        """The postures after each iteration on one step, from the previous step's ``x``: the
        base class warm-starts every step from the one before, records the history the
        workbench evaluates, and repeats the step loop for the ``drift`` column."""
        plant, path = task.plant, []
        for _ in range(self.params.iterations):
            rows = step_residual(task, step, x)  # the rows in force at x
            if rows.error < 1e-9:
                break
            J = rows.jacobian
            damped = J @ J.T + self.params.damping**2 * np.eye(J.shape[0])
            x = np.clip(x + J.T @ np.linalg.solve(damped, rows.weighted), plant.lower, plant.upper)
            path.append(x)
        return path or [x]
