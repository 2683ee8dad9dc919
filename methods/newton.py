"""The pseudoinverse's Newton iterations for one step, compiled by Numba and in Python.

:class:`methods.pseudoinverse.Pseudoinverse` in its common case (a plant with compiled planar
kinematics, a step whose components are all ``eq``, identity ``Gamma``, no hard constraints and
no optimality criteria) runs :func:`solve_step`: the iterations of :func:`iterate`, its Python path on any rows,
(the clamped pseudoinverse or damped step with the null-space pull to the step's start, the
bounds, the backtracking line search) on the compiled kinematics of
:func:`robots.compiled.fk_jacobian`, with no Python and no allocation in the loop; the
pseudoinverse comes from a singular value decomposition by one-sided Jacobi rotations
(:func:`orthogonal_rows`), so no LAPACK call is compiled. Tests hold it to the Python iterations
on the general rows (:class:`workbench.measure.residuals.GeneralRows`, Pinocchio's kinematics) and the
step to ``numpy.linalg.pinv``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numba
import numpy as np

from methods.compiled_path import one_process_at_a_time
from robots.compiled import Kinematics, fk_jacobian, scratch

if TYPE_CHECKING:
    from methods.pseudoinverse import PseudoinverseParams
    from workbench.measure.residuals import StepRows
    from workbench.model.task import Task

LINE_SEARCH_HALVINGS = 12
"""The line search tries ``t = 1, 1/2, ..., 2^-11`` before it gives up the step."""


JACOBI_SWEEPS = 30
"""At most this many sweeps of :func:`orthogonal_rows` over the pairs of rows (two rows need one
or two, four a handful)."""


@numba.njit(cache=True, error_model="numpy", inline="always")
def orthogonal_rows(J: np.ndarray, free: np.ndarray, rows: np.ndarray, Ut: np.ndarray) -> None:
    """The singular value decomposition ``J_F = U S V^T`` of the Jacobian restricted to the
    ``free`` columns (the others taken as 0), by one-sided Jacobi rotations of its rows:
    ``rows`` (m, n) becomes ``U^T J_F = S V^T``, whose rows are orthogonal with norms the
    singular values, and ``Ut`` (m, m) becomes ``U^T``.

    Each rotation makes one pair of rows orthogonal; sweeps over the pairs repeat until every
    pair is orthogonal to rounding. The singular values come out to high relative accuracy
    (Demmel and Veselic 1992), as LAPACK's do.
    """
    m, n = J.shape
    for r in range(m):
        for i in range(n):
            rows[r, i] = J[r, i] if free[i] else 0.0
        for i in range(m):
            Ut[r, i] = 1.0 if i == r else 0.0
    for _ in range(JACOBI_SWEEPS):
        rotated = False
        for p in range(m - 1):
            for q in range(p + 1, m):
                a = b = d = 0.0
                for i in range(n):
                    a += rows[p, i] * rows[p, i]
                    b += rows[p, i] * rows[q, i]
                    d += rows[q, i] * rows[q, i]
                if abs(b) <= 1e-17 * np.sqrt(a * d):
                    continue
                rotated = True
                zeta = (d - a) / (2.0 * b)
                t = (1.0 if zeta >= 0 else -1.0) / (abs(zeta) + np.sqrt(1.0 + zeta * zeta))
                c = 1.0 / np.sqrt(1.0 + t * t)
                s = c * t
                for i in range(n):
                    rows[p, i], rows[q, i] = c * rows[p, i] - s * rows[q, i], s * rows[p, i] + c * rows[q, i]
                for i in range(m):
                    Ut[p, i], Ut[q, i] = c * Ut[p, i] - s * Ut[q, i], s * Ut[p, i] + c * Ut[q, i]
        if not rotated:
            break


@numba.njit(cache=True, error_model="numpy", inline="always")
def free_step(
    J: np.ndarray,
    e: np.ndarray,
    pull: np.ndarray,
    use_pull: bool,
    free: np.ndarray,
    damping: float,
    rows: np.ndarray,
    Ut: np.ndarray,
    gains: np.ndarray,
    out: np.ndarray,
) -> None:
    """``J_F^+ e + (I - J_F^+ J_F) pull_F`` into ``out`` (n,), ``J_F`` the columns of the
    ``free`` units (a clamped unit's column and pull taken as 0, so its step is 0), ``pull``
    ignored unless ``use_pull``; ``J_F^+`` the Moore-Penrose pseudoinverse or, with
    ``damping``, the damped least-squares inverse ``J_F^T (J_F J_F^T + damping^2 I)^-1``.

    From the decomposition of :func:`orthogonal_rows` (``R = U^T J_F``, work arrays ``rows``
    (m, n), ``Ut`` (m, m), ``gains`` (m,)): ``J_F^+ v = sum_i R_i^T f_i (u_i . v)``, with
    ``f_i = 1 / s_i^2`` (0 for ``s_i`` below 1e-10 of the largest, as ``numpy.linalg.pinv``)
    or ``1 / (s_i^2 + damping^2)``; ``u_i . J_F p = R_i . p``.
    """
    m, n = J.shape
    orthogonal_rows(J, free, rows, Ut)
    largest = 0.0
    for r in range(m):
        gains[r] = 0.0
        for i in range(n):
            gains[r] += rows[r, i] * rows[r, i]  # s_r^2
        largest = max(largest, gains[r])
    for r in range(m):
        squared = gains[r]
        if damping != 0.0:
            f = 1.0 / (squared + damping * damping)
        else:
            f = 1.0 / squared if squared > 1e-20 * largest else 0.0  # (1e-10 s_max)^2
        g = 0.0
        for j in range(m):
            g += Ut[r, j] * e[j]
        if use_pull:
            for i in range(n):
                if free[i]:
                    g -= rows[r, i] * pull[i]
        gains[r] = f * g
    for i in range(n):
        if not free[i]:
            out[i] = 0.0
            continue
        out[i] = pull[i] if use_pull else 0.0
        for r in range(m):
            out[i] += rows[r, i] * gains[r]


@numba.njit(cache=True, error_model="numpy", inline="always")
def clamped_step(
    J: np.ndarray,
    e: np.ndarray,
    pull: np.ndarray,
    use_pull: bool,
    x: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    damping: float,
    free: np.ndarray,
    rows: np.ndarray,
    Ut: np.ndarray,
    gains: np.ndarray,
    dx: np.ndarray,
) -> None:
    """The step (:func:`free_step`) with every unit that would leave its bounds clamped out of
    ``J`` and the step recomputed, then ``x + step`` clipped to the bounds: ``dx`` (n,) is the
    clipped point minus ``x``. ``free`` (n,), ``rows`` (m, n), ``Ut`` (m, m) and ``gains`` (m,) are
    work arrays."""
    n = x.shape[0]
    free[:] = True
    for _ in range(n + 1):
        free_step(J, e, pull, use_pull, free, damping, rows, Ut, gains, dx)
        leaving = False
        for i in range(n):
            if free[i] and (x[i] + dx[i] < lower[i] or x[i] + dx[i] > upper[i]):
                free[i] = False
                leaving = True
        if not leaving or not free.any():
            break
    for i in range(n):
        dx[i] = min(max(x[i] + dx[i], lower[i]), upper[i]) - x[i]


@numba.njit(cache=True, error_model="numpy", inline="always")
def residual(target: np.ndarray, y: np.ndarray, r: np.ndarray) -> float:
    """``r = y* - y`` into ``r``; returns its norm."""
    total = 0.0
    for i in range(target.shape[0]):
        r[i] = target[i] - y[i]
        total += r[i] * r[i]
    return np.sqrt(total)


@numba.njit(cache=True, error_model="numpy")
def solve_step(
    k: Kinematics,
    target: np.ndarray,
    start: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    max_iterations: int,
    tolerance: float,
    damping: float,
    nullspace_gain: float,
    path: np.ndarray,
) -> int:
    """Newton iterations from ``start`` (dof,) towards ``y = target`` (target_dim,), articulatory
    units within ``lower`` and ``upper``; the posture after each iteration goes to ``path``
    (max_iterations, dof), and the count is returned. The loop stops when the error
    ``|y* - c(x)|`` is within ``tolerance`` or when no step of the line search reduces it (the
    posture would not move).
    """
    dof, m = start.shape[0], target.shape[0]
    x, candidate, dx, pull = start.copy(), np.empty(dof), np.empty(dof), np.empty(dof)
    free, rows, Ut, gains = np.empty(dof, dtype=np.bool_), np.empty((m, dof)), np.empty((m, m)), np.empty(m)
    y, J, r = np.empty(m), np.empty((m, dof)), np.empty(m)  # at x
    y_try, J_try, r_try = np.empty(m), np.empty((m, dof)), np.empty(m)  # at the candidate
    poses, units = scratch(k)
    fk_jacobian(k, x, y, J, poses, units)
    error = residual(target, y, r)
    count = 0
    use_pull = nullspace_gain != 0.0
    for _ in range(max_iterations):
        if error <= tolerance:
            break
        if use_pull:
            for i in range(dof):
                pull[i] = nullspace_gain * (start[i] - x[i])
        clamped_step(J, r, pull, use_pull, x, lower, upper, damping, free, rows, Ut, gains, dx)
        t, accepted = 1.0, False
        for _ in range(LINE_SEARCH_HALVINGS):
            for i in range(dof):
                candidate[i] = min(max(x[i] + t * dx[i], lower[i]), upper[i])
            fk_jacobian(k, candidate, y_try, J_try, poses, units)
            error_try = residual(target, y_try, r_try)
            if error_try <= error:
                accepted = True
                break
            t *= 0.5
        moved = False
        for i in range(dof):
            moved |= candidate[i] != x[i]
        if not accepted or not moved:
            break  # no step reduces the error: a local minimum or a clamped, unreachable target
        x[:], r[:], J[:, :], error = candidate, r_try, J_try, error_try
        path[count] = x
        count += 1
    return count


@numba.njit(cache=True, error_model="numpy")
def solve_sequence(
    k: Kinematics,
    targets: np.ndarray,
    start: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    max_iterations: int,
    tolerance: float,
    damping: float,
    nullspace_gain: float,
    visited: np.ndarray,
    counts: np.ndarray,
) -> int:
    """:func:`solve_step` for each target of ``targets`` (n, target_dim) in turn, each from the
    final posture of the one before, the first from ``start``: step ``i``'s postures go to
    ``visited`` (at least n * max_iterations, dof) after step ``i - 1``'s, and their count to
    ``counts[i]`` (a step that takes no iteration counts its start posture once); the number of
    rows of ``visited`` written is returned. One call performs a whole sequence, so a study's
    sequence of 256 steps crosses from Python into compiled code once, not 256 times."""
    x = start
    row = 0
    for i in range(targets.shape[0]):
        path = visited[row : row + max_iterations]
        count = solve_step(k, targets[i], x, lower, upper, max_iterations, tolerance, damping, nullspace_gain, path)
        if count == 0:
            path[0] = x
            count = 1
        counts[i] = count
        row += count
        x = visited[row - 1]
    return row


def compile_kernels() -> None:
    """Compile :func:`solve_sequence` for the compiled kinematics of every planar plant (they share
    one signature), or load it from Numba's cache (``cache=True``: beside this file, once per
    machine), one process at a time: the first to come compiles (about 16 s on a quiet core, a
    few times that on a loaded machine) and writes the cache, and the others wait, then load it
    (under a second). A study's parent calls it as its workers start (:meth:`Method.warm_up`), so
    that on a new machine its workers find the kernels compiled instead of each compiling them
    at once. Once this process has the kernel, it returns at once."""
    global _compiled
    if _compiled:
        return
    from robots import load

    robot = load("manipulator-1")
    k, dof = robot.capabilities.compiled, robot.dof
    targets, start, visited, counts = np.zeros((1, 2)), np.zeros(dof), np.empty((1, dof)), np.empty(1, dtype=np.int64)
    with one_process_at_a_time():  # the plant's bounds are read-only arrays, a type of their own to Numba
        solve_sequence(k, targets, start, robot.lower, robot.upper, 1, 0.0, 0.0, 0.0, visited, counts)
    _compiled = True


_compiled = False  # whether this process has compiled or loaded solve_sequence (compile_kernels)


WELL_CONDITIONED = 1e-6
""":func:`step_inverse` writes ``J^+`` out from ``J J^T`` (two rows: the closed-form 2 x 2 inverse)
only where its eigenvalues' ratio exceeds this (``J``'s condition number below 1000), so that
squaring the condition loses at most six digits of a step that the next Newton iteration
corrects; other Jacobians take ``numpy.linalg.pinv`` (or, damped, a linear solve)."""


def step_inverse(J: np.ndarray, damping: float) -> np.ndarray:
    """``J^+`` or ``J^T (J J^T + damping^2 I)^-1``; shape ``(..., n, m)`` for ``J`` ``(..., m, n)``.

    One ``J`` of two rows whose ``J J^T`` (plus ``damping^2 I``) is well conditioned
    (:data:`WELL_CONDITIONED`) is inverted in closed form, ``J^T`` times the 2 x 2
    inverse.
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


def iterate(task: Task, rows: StepRows, x_prev: np.ndarray, p: PseudoinverseParams) -> list[np.ndarray]:
    """The postures after each Newton iteration from ``x_prev`` on the step's ``rows`` (none
    if it meets the step), with the parameters ``p``: the general path of
    :class:`methods.pseudoinverse.Pseudoinverse`."""
    lower, upper = task.plant.lower, task.plant.upper
    x = x_prev.copy()
    path = []
    for iteration in range(p.max_iterations):
        now = rows.residual(x)
        if now.error <= p.tolerance:
            break
        pull = _pull(task, p, x_prev, x, iteration)
        dx = _clamped_step(now.jacobian, now.weighted, pull, x, lower, upper, p.damping)
        x_next = _line_search(rows, x, dx, now.error, lower, upper)
        if (x_next == x).all():
            break  # no step reduces the error: a local minimum or a clamped, unreachable target
        x = x_next
        path.append(x)
    return path


def _pull(task: Task, p: PseudoinverseParams, x_prev: np.ndarray, x: np.ndarray, iteration: int) -> np.ndarray | None:
    """The null-space pull ``z`` at ``x``, or ``None`` where it is 0 (no gain, no criteria)."""
    if p.nullspace_gain == 0 and not task.criteria:
        return None
    pull = p.nullspace_gain * (x_prev - x)
    for criterion in task.criteria:
        k = criterion.function.value(x) - criterion.target
        pull = pull - criterion.gain(iteration) * criterion.function.jacobian(x).T @ k
    return pull


def _clamped_step(
    J: np.ndarray,
    e: np.ndarray,
    pull: np.ndarray | None,
    x: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    damping: float,
) -> np.ndarray:
    """The Newton step with units that would leave their bounds clamped out of ``J``
    (``pull`` ``None``: no null-space term)."""
    free = np.ones(x.shape[0], dtype=bool)
    clamped = False
    for _ in range(x.shape[0] + 1):
        Jf = J[:, free] if clamped else J
        inverse = step_inverse(Jf, damping)  # (n_free, m)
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


def _line_search(
    rows: StepRows,
    x: np.ndarray,
    dx: np.ndarray,
    error: float,
    lower: np.ndarray,
    upper: np.ndarray,
    halvings: int = LINE_SEARCH_HALVINGS,
) -> np.ndarray:
    """``x + t dx`` with the largest ``t = 2^-j`` that does not increase the step error."""
    t = 1.0
    for _ in range(halvings):
        candidate = np.minimum(np.maximum(x + t * dx, lower), upper)  # np.clip, faster
        if rows.error(candidate) <= error:
            return candidate
        t *= 0.5
    return x
