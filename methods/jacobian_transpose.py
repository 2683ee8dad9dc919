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
  sufficient decrease ``E(x+) <= E(x) - 1e-4 d . (x+ - x)``, and ``E(x+) < E(x)``: near a
  stationary point the bound rounds to ``E(x)`` itself, and without the strict decrease steps of
  1e-24 that leave ``E`` unchanged would be accepted until ``max_iterations``. Growing the trial
  by two lets the step follow the local curvature of ``E``, which fixed steps cannot.
- ``fixed``: the literal rule with the given ``alpha``, no line search; it converges only when
  ``alpha < 2 / lambda_max(J^T Gamma J)`` along the way.

A step ends when its error is within ``tolerance``, when no trial step decreases ``E`` (a
stationary point: a local minimum, or a target out of reach with the bounds), or after
``max_iterations``. Like the pseudoinverse it has no memory of later steps, so the trajectory is
only as smooth as warm starts make it.

Two paths compute the same iterations: in the common case (a plant that declares compiled
kinematics, every component ``eq``, identity ``Gamma``, no hard constraints or criteria:
:func:`methods.compiled_path.compiled_kinematics`) a whole sequence runs compiled by Numba
(:func:`descend_sequence`), otherwise each step in Python on the rows of
:func:`workbench.measure.residuals.step_rows`. They differ by the kinematics' rounding only
(1e-15, which a long descent can carry further): ``tests/test_jacobian_transpose.py`` holds them
to each other.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import partial
from typing import Literal

import numba
import numpy as np

from methods.compiled_path import compiled_kinematics, compiled_performer, one_process_at_a_time
from methods.newton import residual
from robots.compiled import Kinematics, fk_jacobian, scratch
from workbench.interface.parameters import check_stepwise
from workbench.interface.stepwise import SequenceSolver, StepwiseMethod, performer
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


@numba.njit(cache=True, error_model="numpy", inline="always")
def squares(r: np.ndarray) -> float:
    """``r . r``."""
    total = 0.0
    for value in r:
        total += value * value
    return total


@numba.njit(cache=True, error_model="numpy")
def descend_step(
    k: Kinematics,
    target: np.ndarray,
    start: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    alpha: float,
    armijo: bool,
    max_iterations: int,
    tolerance: float,
    path: np.ndarray,
) -> int:
    """The iterations of :meth:`JacobianTranspose.solve_step` on equality rows with identity
    ``Gamma`` (``E = 1/2 |y* - c(x)|^2``, ``d = J^T (y* - c(x))``) from ``start`` (dof,), with
    the Armijo line search (``armijo``) or the fixed step ``alpha``; the posture after each
    iteration goes to ``path`` (max_iterations, dof), and the count is returned."""
    dof, m = start.shape[0], target.shape[0]
    x, candidate, d = start.copy(), np.empty(dof), np.empty(dof)
    y, J, r = np.empty(m), np.empty((m, dof)), np.empty(m)  # at x
    y_try, J_try, r_try = np.empty(m), np.empty((m, dof)), np.empty(m)  # at the candidate
    poses, units = scratch(k)
    fk_jacobian(k, x, y, J, poses, units)
    error = residual(target, y, r)
    count = 0
    for iteration in range(max_iterations):
        held = True  # every unit held at its bounds
        for i in range(dof):
            d[i] = 0.0
            for j in range(m):
                d[i] += J[j, i] * r[j]
            if (x[i] <= lower[i] and d[i] < 0) or (x[i] >= upper[i] and d[i] > 0):
                d[i] = 0.0
            held &= d[i] == 0.0
        if error <= tolerance or held:
            break
        if armijo:
            energy = 0.5 * squares(r)
            trial, accepted = GROWTH * alpha if iteration else alpha, False
            for _ in range(HALVINGS):
                decrease, moved = 0.0, False
                for i in range(dof):
                    candidate[i] = min(max(x[i] + trial * d[i], lower[i]), upper[i])
                    decrease += d[i] * (candidate[i] - x[i])
                    moved |= candidate[i] != x[i]
                if not moved:
                    break
                fk_jacobian(k, candidate, y_try, J_try, poses, units)
                error_try = residual(target, y_try, r_try)
                energy_try = 0.5 * squares(r_try)
                if energy_try <= energy - ARMIJO * decrease and energy_try < energy:
                    accepted = True
                    break
                trial *= 0.5
            if not accepted:
                break  # no step decreases E: a stationary point
            alpha = trial
        else:
            for i in range(dof):
                candidate[i] = min(max(x[i] + alpha * d[i], lower[i]), upper[i])
            fk_jacobian(k, candidate, y_try, J_try, poses, units)
            error_try = residual(target, y_try, r_try)
        x[:], r[:], J[:, :], error = candidate, r_try, J_try, error_try
        path[count] = x
        count += 1
    return count


@numba.njit(cache=True, error_model="numpy")
def descend_sequence(
    k: Kinematics,
    targets: np.ndarray,
    start: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    alpha: float,
    armijo: bool,
    max_iterations: int,
    tolerance: float,
    visited: np.ndarray,
    counts: np.ndarray,
) -> int:
    """:func:`descend_step` for each target of ``targets`` (n, target_dim) in turn, each from the
    final posture of the one before: step ``i``'s postures go to ``visited`` (at least n *
    max_iterations, dof) after step ``i - 1``'s, their count to ``counts[i]`` (a step that takes
    no iteration counts its start posture once); the number of rows written is returned."""
    x, row = start, 0
    for i in range(targets.shape[0]):
        path = visited[row : row + max_iterations]
        count = descend_step(k, targets[i], x, lower, upper, alpha, armijo, max_iterations, tolerance, path)
        if count == 0:
            path[0] = x
            count = 1
        counts[i], row = count, row + count
        x = visited[row - 1]
    return row


def compile_kernel() -> None:
    """Compile :func:`descend_sequence`, or load it from Numba's cache, one process of the
    checkout at a time (as :func:`methods.newton.compile_kernels`)."""
    global _compiled
    if _compiled:
        return
    from robots import load

    robot = load("manipulator-1")
    k, dof = robot.capabilities.compiled, robot.dof
    visited, counts = np.empty((1, dof)), np.empty(1, dtype=np.int64)
    targets, start = np.zeros((1, 2)), np.zeros(dof)
    with one_process_at_a_time():
        descend_sequence(k, targets, start, robot.lower, robot.upper, 1.0, True, 1, 0.0, visited, counts)
    _compiled = True


_compiled = False  # whether this process has compiled or loaded descend_sequence (compile_kernel)


class JacobianTranspose(StepwiseMethod):
    """Per-step stiffness control x <- x + alpha J^T Gamma H (y* - c(x)) within the bounds (eq. 8)."""

    Params = JacobianTransposeParams

    @classmethod
    def warm_up(cls) -> None:
        """Compile the descent, or load it from Numba's cache (:func:`compile_kernel`)."""
        compile_kernel()

    def setup(self, task: Task) -> None:
        """Load the compiled descent (:meth:`warm_up`)."""
        self.warm_up()

    def sequence_solver(self, task: Task, seed: int) -> SequenceSolver:
        """A sequence whose every step takes the compiled path is performed in one compiled call
        (:func:`descend_sequence`), any other step by step (:meth:`solve_step`)."""
        return compiled_performer(task, performer(self.solve_step), partial(self._compiled_loop, task))

    def _compiled_loop(
        self, task: Task, compiled: Kinematics, targets: np.ndarray, x: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """The compiled descent on ``targets`` (n, target_dim) from ``x``: the postures it visited
        and each step's count of them."""
        p = self.params
        visited = np.empty((len(targets) * p.max_iterations, x.shape[0]))
        counts = np.empty(len(targets), dtype=np.int64)
        settings = (p.alpha, p.step_rule == "armijo", p.max_iterations, p.tolerance)
        lower, upper = task.plant.lower, task.plant.upper
        return visited[: descend_sequence(compiled, targets, x, lower, upper, *settings, visited, counts)], counts

    def solve_step(self, task: Task, step: StepConstraint, x_prev: np.ndarray) -> list[np.ndarray]:
        """Jacobian-transpose iterations for one step from ``x_prev``; the postures after each
        (compiled where the step takes the compiled path, :meth:`sequence_solver`)."""
        p, lower, upper = self.params, task.plant.lower, task.plant.upper
        rows, alpha = step_rows(task, step), p.alpha
        compiled = compiled_kinematics(task, rows)
        if compiled is not None:
            return self._compiled_loop(task, compiled, rows.target[None], x_prev)[0]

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
        sufficient decrease of ``E``, and a decrease (criteria at iteration ``iteration``'s
        gains), with that ``alpha``; ``None`` if none does."""
        lower, upper = task.plant.lower, task.plant.upper
        for _ in range(HALVINGS):
            candidate = np.clip(x + alpha * d, lower, upper)
            moved = candidate - x
            if not moved.any():
                return None
            energy_try = descent(task, rows, candidate, iteration).energy
            if energy_try <= energy - ARMIJO * float(d @ moved) and energy_try < energy:
                return candidate, alpha
            alpha *= 0.5
        return None
