"""Jacobian-pseudoinverse inverse kinematics, step by step: the classical per-step baseline.

For each step ``i`` of a sequence, warm-started from step ``i-1``'s posture, Newton iterations on
the rows in force (:func:`workbench.measure.residuals.step_residual`: free components dropped,
inequality rows only while violated)::

    x <- x + J_A^+ Gamma H (y* - c(x)) + (I - J_A^+ J_A) z

``J_A`` is the Jacobian of the active rows restricted to the units not clamped at a bound, ``J^+``
its Moore-Penrose pseudoinverse (or the damped least-squares inverse
``J^T (J J^T + damping^2 I)^-1``), and ``z`` an optional null-space pull
``nullspace_gain * (x_{i-1} - x)`` towards the previous posture, minus the gradients of the
task's optimality criteria at their scheduled gains. Bounds are kept by clamping: a unit the step
would push past its bound is fixed there and the step is recomputed without it. A backtracking
line search halves the step until the error does not grow.

Two paths compute the same iterations, and :meth:`Pseudoinverse.solve_step` alone picks one:
in the common case (a plant that declares compiled kinematics, as the paper's planar arms do,
every component ``eq``, identity ``Gamma``, no hard constraints or criteria) they run compiled by
Numba (:func:`methods.newton.solve_step`); otherwise :func:`methods.newton.iterate` runs them in
Python on the rows of :func:`workbench.measure.residuals.step_rows`. They differ by the kinematics'
rounding only (1e-15): ``tests/test_fast_paths.py`` holds them to the same iterations, every
iterate within 1e-9, on reachable, edge and unreachable targets.

The per-step problem has no memory of the steps after it, so the trajectory is smooth only as far
as warm starts and the null-space pull make it; ``trajopt`` gives the smoothest one.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import partial
from typing import Literal

import numpy as np

from methods import newton
from methods.compiled_path import compiled_kinematics, compiled_performer
from robots.compiled import Kinematics
from workbench.interface.parameters import check_stepwise
from workbench.interface.stepwise import SequenceSolver, StepwiseMethod, performer, start_posture
from workbench.measure.residuals import step_rows
from workbench.model.constraints import StepConstraint
from workbench.model.task import Task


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
        check_stepwise(self)
        if not self.damping >= 0:
            raise ValueError(f"damping must be >= 0, got {self.damping}")
        if not 0 <= self.nullspace_gain <= 1:
            raise ValueError(f"nullspace_gain must be in [0, 1], got {self.nullspace_gain}")


_WARM_PATHS: set[bool] = set()
"""The paths (compiled or not) this process has run once (:meth:`Pseudoinverse.setup`)."""


class Pseudoinverse(StepwiseMethod):
    """Per-step Newton IK on the masked constraint rows with the Jacobian pseudoinverse."""

    Params = PseudoinverseParams

    @classmethod
    def warm_up(cls) -> None:
        """Compile the Newton loop, or load it from Numba's cache, one process of the checkout
        at a time (:func:`methods.newton.compile_kernels`)."""
        newton.compile_kernels()

    def setup(self, task: Task) -> None:
        """Load the compiled Newton loop (:meth:`warm_up`: from the cache, or compiled on a
        machine's first run, about 16 s of one core), then, the first time this process takes the task's
        path (compiled or Python), solve its first step once from the centre, result unused, so
        that a process's first row is timed like its tenth."""
        self.warm_up()
        step = task.sequences[0].steps[0]
        path = compiled_kinematics(task, step_rows(task, step)) is not None
        if path not in _WARM_PATHS:
            self.solve_step(task, step, start_posture(task, "center", None))
            _WARM_PATHS.add(path)

    def solve_step(self, task: Task, step: StepConstraint, x_prev: np.ndarray) -> list[np.ndarray] | np.ndarray:
        """Newton iterations for one step from ``x_prev``: the postures after each iteration
        (``[x_prev]`` if there are none), compiled where the step's rows are
        :class:`workbench.measure.residuals.EqualityRows`, the task has no optimality criteria and the
        plant declares compiled kinematics (:func:`methods.newton.solve_sequence` of one step),
        else in Python (:func:`methods.newton.iterate`)."""
        rows = step_rows(task, step)
        compiled = compiled_kinematics(task, rows)
        if compiled is None:
            return newton.iterate(task, rows, x_prev, self.params) or [x_prev.copy()]
        return self._compiled_loop(task, compiled, rows.target[None], x_prev)[0]

    def sequence_solver(self, task: Task, seed: int) -> SequenceSolver:
        """A sequence whose every step takes the compiled loop is performed in one compiled call
        (:func:`methods.newton.solve_sequence`; :func:`methods.compiled_path.compiled_performer`),
        any other step by step (:meth:`solve_step`)."""
        return compiled_performer(task, performer(self.solve_step), partial(self._compiled_loop, task))

    def _compiled_loop(
        self, task: Task, compiled: Kinematics, targets: np.ndarray, x: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """The compiled Newton loop on ``targets`` (n, target_dim) from ``x``: the postures it
        visited (:attr:`Performance.visited`) and each step's count of them."""
        p = self.params
        visited = np.empty((len(targets) * p.max_iterations, x.shape[0]))
        counts = np.empty(len(targets), dtype=np.int64)
        settings = (p.max_iterations, p.tolerance, p.damping, p.nullspace_gain)
        lower, upper = task.plant.lower, task.plant.upper
        return visited[: newton.solve_sequence(compiled, targets, x, lower, upper, *settings, visited, counts)], counts
