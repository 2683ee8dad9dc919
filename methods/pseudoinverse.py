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
from typing import TYPE_CHECKING, Literal, NamedTuple

import numpy as np

from workbench.constraints import StepConstraint
from workbench.method import Method, Solution
from workbench.registry import register
from workbench.residuals import StepRows, step_rows
from workbench.stepwise import solve_stepwise
from workbench.task import Task

if TYPE_CHECKING:
    from robots import Robot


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


WELL_CONDITIONED = 1e-6
""":func:`_inverse` (one Jacobian) and :func:`_steps` (stacked rows) write ``J^+`` out from
``J J^T`` only where its eigenvalues' ratio exceeds this (``J``'s condition number below 1000), so
that squaring the condition loses at most six digits of a step that the next Newton iteration
corrects; other Jacobians take ``numpy.linalg.pinv``."""


def _inverse(J: np.ndarray, damping: float) -> np.ndarray:
    """``J^+`` or ``J^T (J J^T + damping^2 I)^-1``; shape ``(..., n, m)`` for ``J`` ``(..., m, n)``.

    One ``J`` of two rows whose ``J J^T`` (plus ``damping^2 I``) is well conditioned
    (:data:`WELL_CONDITIONED`) is inverted in closed form, ``J^T`` times the 2 x 2 inverse.
    """
    if J.ndim == 2 and J.shape[0] == 2:
        (a, b), (_, d) = (J @ J.T).tolist()
        a, d = a + damping**2, d + damping**2
        det = a * d - b * b
        if det > WELL_CONDITIONED * (a + d) ** 2:
            return J.T @ np.array([[d / det, -b / det], [-b / det, a / det]])
    if damping == 0:
        return np.linalg.pinv(J, rcond=1e-10)
    Jt = np.swapaxes(J, -1, -2)
    eye = np.eye(J.shape[-2])
    return Jt @ np.linalg.solve(J @ Jt + damping**2 * eye, np.broadcast_to(eye, J.shape[:-1] + (J.shape[-2],)))


@register("pseudoinverse")
class Pseudoinverse(Method):
    """Per-step Newton IK on the masked constraint rows with the Jacobian pseudoinverse."""

    Params = PseudoinverseParams

    def solve(self, task: Task, seed: int) -> Solution:
        return solve_stepwise(task, seed, self.params.start, self._solve_step)

    def _solve_step(self, task: Task, step: StepConstraint, x_prev: np.ndarray) -> list[np.ndarray]:
        """Newton iterations for one step from ``x_prev``; the postures after each iteration.

        The rows come from :func:`workbench.residuals.step_rows` (evaluated straight from the
        robot in the common case of ``eq`` targets).
        """
        p = self.params
        lower, upper = task.plant.lower, task.plant.upper
        rows = step_rows(task, step)
        x = x_prev.copy()
        path = []
        for iteration in range(p.max_iterations):
            now = rows.residual(x)
            if now.error <= p.tolerance:
                break
            dx = self._clamped_step(now.jacobian, now.weighted, self._pull(task, x_prev, x, iteration), x,
                                    lower, upper)
            x_next = self._line_search(rows, x, dx, now.error, lower, upper)
            if (x_next == x).all():
                break  # no step reduces the error: a local minimum or a clamped, unreachable target
            x = x_next
            path.append(x)
        return path or [x]

    def _pull(self, task: Task, x_prev: np.ndarray, x: np.ndarray, iteration: int) -> np.ndarray | None:
        """The null-space pull ``z`` at ``x``, or ``None`` where it is 0 (no gain, no criteria)."""
        if self.params.nullspace_gain == 0 and not task.criteria:
            return None
        pull = self.params.nullspace_gain * (x_prev - x)
        for criterion in task.criteria:
            k = criterion.function.value(x) - criterion.target
            pull = pull - criterion.gain(iteration) * criterion.function.jacobian(x).T @ k
        return pull

    def _clamped_step(self, J: np.ndarray, e: np.ndarray, pull: np.ndarray | None, x: np.ndarray,
                      lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
        """The Newton step with units that would leave their bounds clamped out of ``J``
        (``pull`` ``None``: no null-space term)."""
        free = np.ones(x.shape[0], dtype=bool)
        clamped = False
        for _ in range(x.shape[0] + 1):
            Jf = J[:, free] if clamped else J
            inverse = _inverse(Jf, self.params.damping)  # (n_free, m)
            step = inverse @ e
            if pull is not None:
                step = step + (np.eye(Jf.shape[1]) - inverse @ Jf) @ pull[free]
            if clamped:
                dx = np.zeros_like(x)
                dx[free] = step
            else:
                dx = step
            target = x + dx
            leaving = (target < lower) | (target > upper)
            if clamped:
                leaving &= free
            if not leaving.any():
                break
            free &= ~leaving
            clamped = True
            if not free.any():
                break
        return np.minimum(np.maximum(target, lower), upper) - x  # np.clip, faster

    @staticmethod
    def _line_search(rows: StepRows, x: np.ndarray, dx: np.ndarray, error: float, lower: np.ndarray,
                     upper: np.ndarray, halvings: int = 12) -> np.ndarray:
        """``x + t dx`` with the largest ``t = 2^-j`` that does not increase the step error."""
        t = 1.0
        for _ in range(halvings):
            candidate = np.minimum(np.maximum(x + t * dx, lower), upper)  # np.clip, faster
            if rows.error(candidate) <= error:
                return candidate
            t *= 0.5
        return x


class BatchSolution(NamedTuple):
    """What :func:`solve_batch` returns.

    Attributes:
        x: The postures (N, dof), within the bounds.
        error: Each target's remaining error ``|y* - c(x)|`` (N,), workspace units.
        iterations: Newton iterations each target took (N,).
    """

    x: np.ndarray
    error: np.ndarray
    iterations: np.ndarray


STALL_ITERATIONS = 3
""":func:`solve_batch` stops a row whose error has not decreased over this many iterations: at a
clamped local minimum a row can keep moving by rounding (1e-16) with the same error, where the
per-step method meets a step that does not move at all."""


def solve_batch(robot: Robot, targets: np.ndarray, x0: np.ndarray | None = None,
                params: PseudoinverseParams | None = None) -> BatchSolution:
    """The per-step Newton iterations of :class:`Pseudoinverse` for N equality targets at once.

    Each target ``y*`` (a row of ``targets``, (N, target_dim), every component ``eq``, identity
    ``Gamma``) is solved from its row of ``x0`` (N, dof; default the centre of the bounds) as
    :meth:`Pseudoinverse._solve_step` solves one step: the same clamped pseudoinverse (or damped)
    step, null-space pull to the start, bounds and backtracking line search, with the stacked
    targets in NumPy arrays and the robot's closed-form batched kinematics
    (:meth:`robots.Robot.batch_jacobian`), so the postures equal the single solver's to rounding.
    The line search evaluates ``y`` and ``J`` together, and the next iteration starts from them.
    A row also stops after :data:`STALL_ITERATIONS` iterations without a decrease of its error.
    ``params.start`` is not used (``x0`` is the start).
    """
    p = params or PseudoinverseParams()
    targets = np.asarray(targets, dtype=float)
    if targets.ndim != 2 or targets.shape[1] != robot.target_dim or not np.all(np.isfinite(targets)):
        raise ValueError(f"targets must be a finite (N, {robot.target_dim}) array, got shape {targets.shape}")
    lower, upper = robot.lower, robot.upper
    start = np.zeros((len(targets), robot.dof)) if x0 is None else np.array(x0, dtype=float)
    if start.shape != (len(targets), robot.dof):
        raise ValueError(f"x0 must have shape ({len(targets)}, {robot.dof}), got {start.shape}")
    start = np.clip(start, lower, upper)
    x = start.copy()
    iterations = np.zeros(len(x), dtype=int)
    stalled = np.zeros(len(x), dtype=int)  # iterations since the error last decreased
    y, J = robot.batch_jacobian(x)
    error = np.linalg.norm(targets - y, axis=1)
    active = np.flatnonzero(error > p.tolerance)
    y, J = y[active], J[active]
    for _ in range(p.max_iterations):
        if active.size == 0:
            break
        xa, ta, ea = x[active], targets[active], error[active]
        pull = None if p.nullspace_gain == 0 else p.nullspace_gain * (start[active] - xa)
        dx = _clamped_steps(J, ta - y, pull, xa, lower, upper, p.damping)
        x_next, moved, error_next, y, J = _line_searches(robot, ta, xa, dx, ea, lower, upper)
        x[active] = x_next
        iterations[active] += moved
        error[active] = error_next
        stalled[active] = np.where(error_next < ea, 0, stalled[active] + 1)
        keep = moved & (error_next > p.tolerance) & (stalled[active] < STALL_ITERATIONS)
        active, y, J = active[keep], y[keep], J[keep]
    return BatchSolution(x, error, iterations)


def _clamped_steps(J: np.ndarray, e: np.ndarray, pull: np.ndarray | None, x: np.ndarray, lower: np.ndarray,
                   upper: np.ndarray, damping: float) -> np.ndarray:
    """:meth:`Pseudoinverse._clamped_step` for stacked rows: J (N, m, n), e (N, m), pull (or
    ``None``), x (N, n). A clamped unit's column of ``J`` (and its pull) is zeroed rather than
    removed: the same ``J J^T`` term by term, and its step is then 0."""
    n = x.shape[1]
    dx = _steps(J, e, pull, damping)  # every unit free
    target = x + dx
    leaving = (target < lower) | (target > upper)
    rows = np.flatnonzero(leaving.any(1) & ~leaving.all(1))  # the rows to clamp, and their arrays:
    free, Jr, er, xr = ~leaving[rows], J[rows], e[rows], x[rows]
    pr = None if pull is None else pull[rows]
    for _ in range(n):
        if rows.size == 0:
            break
        step = _steps(Jr * free[:, None, :], er, None if pr is None else pr * free, damping)
        tr = xr + step
        leaving = free & ((tr < lower) | (tr > upper))
        free &= ~leaving
        again = leaving.any(1) & free.any(1)
        dx[rows], target[rows] = step, tr  # final for the rows that stop here
        rows, free, Jr, er, xr = rows[again], free[again], Jr[again], er[again], xr[again]
        pr = None if pr is None else pr[again]
    return np.minimum(np.maximum(target, lower), upper, out=target) - x  # np.clip, faster


def _steps(J: np.ndarray, e: np.ndarray, pull: np.ndarray | None, damping: float) -> np.ndarray:
    """``J^+ e + (I - J^+ J) pull`` per row, J (N, m, n), with ``J^+`` as :func:`_inverse`
    (``pull`` ``None``: ``J^+ e``).

    For two rows (a planar endpoint) ``J^+ = J^T (J J^T + damping^2 I)^-1`` is written out with
    the 2 x 2 inverse in elementwise operations, where ``J J^T`` is well conditioned
    (:data:`WELL_CONDITIONED`); the other rows, and Jacobians of other heights, take
    :func:`_inverse`.
    """
    if J.shape[1] != 2:
        return _steps_by_inverse(J, e, pull, damping)
    j0, j1 = J[:, 0], J[:, 1]
    a = np.sum(j0 * j0, axis=1) + damping**2
    b = np.sum(j0 * j1, axis=1)
    d = np.sum(j1 * j1, axis=1) + damping**2
    det = a * d - b * b
    closed = det > WELL_CONDITIONED * (a + d) ** 2  # lambda_min / lambda_max > WELL_CONDITIONED

    def solve(r0: np.ndarray, r1: np.ndarray) -> np.ndarray:
        with np.errstate(divide="ignore", invalid="ignore"):
            w0, w1 = (d * r0 - b * r1) / det, (a * r1 - b * r0) / det
            return j0 * w0[:, None] + j1 * w1[:, None]

    dx = solve(e[:, 0], e[:, 1])
    if pull is not None and pull.any():
        dx += pull - solve(np.sum(j0 * pull, axis=1), np.sum(j1 * pull, axis=1))
    if not closed.all():
        dx[~closed] = _steps_by_inverse(J[~closed], e[~closed], None if pull is None else pull[~closed], damping)
    return dx


def _steps_by_inverse(J: np.ndarray, e: np.ndarray, pull: np.ndarray | None, damping: float) -> np.ndarray:
    """:func:`_steps` through :func:`_inverse` (stacked ``pinv`` or damped solve)."""
    inverse = _inverse(J, damping)
    dx = np.einsum("kij,kj->ki", inverse, e)
    if pull is None:
        return dx
    return dx + pull - np.einsum("kij,kj->ki", inverse, np.einsum("kij,kj->ki", J, pull))


def _line_searches(robot: Robot, targets: np.ndarray, x: np.ndarray, dx: np.ndarray, error: np.ndarray,
                   lower: np.ndarray, upper: np.ndarray,
                   halvings: int = 12) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:meth:`Pseudoinverse._line_search` for stacked rows: the new postures, whether each moved,
    and at the new postures the error, ``y`` and ``J`` (evaluated with each candidate)."""
    out = np.minimum(np.maximum(x + dx, lower), upper)  # t = 1 for every row; np.clip, faster
    out_y, out_J = robot.batch_jacobian(out, check=False)
    out_error = np.linalg.norm(targets - out_y, axis=1)
    pending = np.flatnonzero(out_error > error)
    t = 0.5
    for _ in range(halvings - 1):
        if pending.size == 0:
            break
        candidate = np.minimum(np.maximum(x[pending] + t * dx[pending], lower), upper)
        y, J = robot.batch_jacobian(candidate, check=False)
        candidate_error = np.linalg.norm(targets[pending] - y, axis=1)
        accepted = candidate_error <= error[pending]
        rows = pending[accepted]
        out[rows], out_error[rows], out_y[rows], out_J[rows] = (
            candidate[accepted], candidate_error[accepted], y[accepted], J[accepted])
        pending = pending[~accepted]
        t *= 0.5
    out[pending], out_error[pending] = x[pending], error[pending]  # no step reduces the error
    moved = np.any(out != x, axis=1)
    return out, moved, out_error, out_y, out_J
