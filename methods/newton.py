"""The pseudoinverse's Newton iterations for one step, compiled by Numba.

:class:`methods.pseudoinverse.Pseudoinverse` in its common case (a planar robot, a step whose
components are all ``eq``, identity ``Gamma``, no hard constraints and no optimality criteria)
and :func:`methods.pseudoinverse.solve_batch` run :func:`solve_step`: the iterations of
``Pseudoinverse._iterate`` (the clamped pseudoinverse or damped step with the null-space pull to
the step's start, the bounds, the backtracking line search) on the compiled kinematics of
:func:`robots.compiled.fk_jacobian`, with no Python and no allocation in the loop. Tests hold it
to the Python iterations on the general rows (:class:`workbench.residuals.GeneralRows`,
Pinocchio's kinematics).
"""

from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np

from robots.compiled import Kinematics, fk_jacobian, scratch

LINE_SEARCH_HALVINGS = 12
"""The line search tries ``t = 1, 1/2, ..., 2^-11`` before it gives up the step."""


@numba.njit(cache=True, error_model="numpy")
def inverse(J: np.ndarray, damping: float) -> np.ndarray:
    """``J^+`` (``damping`` 0: Moore-Penrose, singular values below 1e-10 of the largest cut)
    or the damped least-squares inverse ``J^T (J J^T + damping^2 I)^-1``, (n, m) for ``J``
    (m, n), both from the singular value decomposition ``J = U S V^T``: ``V f(S) U^T`` with
    ``f(s) = 1 / s`` or ``s / (s^2 + damping^2)``."""
    U, S, Vt = np.linalg.svd(J, full_matrices=False)
    if damping == 0.0:
        f = np.where(S > 1e-10 * S[0], 1.0 / np.maximum(S, 1e-300), 0.0)
    else:
        f = S / (S * S + damping * damping)
    return np.ascontiguousarray(Vt.T) @ np.ascontiguousarray((U * f).T)


@numba.njit(cache=True, error_model="numpy", inline="always")
def orthogonal_rows(J: np.ndarray, free: np.ndarray, rows: np.ndarray) -> tuple[float, float]:
    """The singular value decomposition ``J_F = U S V^T`` of a two-row Jacobian restricted to
    the ``free`` columns (the others taken as 0), by one-sided Jacobi rotations of its rows:
    ``rows`` (2, n) becomes ``U^T J_F = S V^T``, whose rows are orthogonal with norms the
    singular values. Returns ``U``'s cosine and sine: ``u_0 = (c, -s)``, ``u_1 = (s, c)``.

    For two rows one rotation orthogonalises them up to rounding, which a second corrects; the
    singular values come out to high relative accuracy (Demmel and Veselic 1992), as LAPACK's.
    """
    n = J.shape[1]
    for i in range(n):
        rows[0, i], rows[1, i] = (J[0, i], J[1, i]) if free[i] else (0.0, 0.0)
    c, s = 1.0, 0.0
    for _ in range(3):
        a = b = d = 0.0
        for i in range(n):
            a += rows[0, i] * rows[0, i]
            b += rows[0, i] * rows[1, i]
            d += rows[1, i] * rows[1, i]
        if abs(b) <= 1e-17 * np.sqrt(a * d):
            break
        zeta = (d - a) / (2.0 * b)
        t = (1.0 if zeta >= 0 else -1.0) / (abs(zeta) + np.sqrt(1.0 + zeta * zeta))
        cr = 1.0 / np.sqrt(1.0 + t * t)
        sr = cr * t
        for i in range(n):
            rows[0, i], rows[1, i] = cr * rows[0, i] - sr * rows[1, i], sr * rows[0, i] + cr * rows[1, i]
        c, s = c * cr - s * sr, s * cr + c * sr
    return c, s


@numba.njit(cache=True, error_model="numpy", inline="always")
def free_step(J: np.ndarray, e: np.ndarray, pull: np.ndarray, use_pull: bool, free: np.ndarray,
              damping: float, rows: np.ndarray, out: np.ndarray) -> None:
    """``J_F^+ e + (I - J_F^+ J_F) pull_F`` into ``out`` (n,), ``J_F`` the columns of the
    ``free`` units (a clamped unit's column and pull taken as 0, so its step is 0), ``pull``
    ignored unless ``use_pull``; ``J_F^+`` the pseudoinverse or, with ``damping``, the damped
    least-squares inverse (:func:`inverse`).

    Two rows (a planar endpoint) take the decomposition of :func:`orthogonal_rows` (``rows``
    (2, n) its work array): with ``R = U^T J_F``, ``J_F^+ v = sum_i R_i^T f_i (u_i . v)``,
    ``f_i = 1 / s_i^2`` (0 for ``s_i`` below 1e-10 of the largest, as ``numpy.linalg.pinv``) or
    ``1 / (s_i^2 + damping^2)``, and ``u_i . J_F p = R_i . p``. Other heights take :func:`inverse`.
    """
    m, n = J.shape
    if m == 2:
        c, s = orthogonal_rows(J, free, rows)
        s0 = s1 = 0.0
        for i in range(n):
            s0 += rows[0, i] * rows[0, i]
            s1 += rows[1, i] * rows[1, i]
        if damping == 0.0:
            cut = 1e-20 * max(s0, s1)  # (1e-10 of the largest singular value)^2
            f0, f1 = (1.0 / s0 if s0 > cut else 0.0), (1.0 / s1 if s1 > cut else 0.0)
        else:
            f0, f1 = 1.0 / (s0 + damping * damping), 1.0 / (s1 + damping * damping)
        g0, g1 = f0 * (c * e[0] - s * e[1]), f1 * (s * e[0] + c * e[1])
        h0 = h1 = 0.0
        if use_pull:
            for i in range(n):
                if free[i]:
                    h0 += rows[0, i] * pull[i]
                    h1 += rows[1, i] * pull[i]
            h0, h1 = f0 * h0, f1 * h1
        for i in range(n):
            if not free[i]:
                out[i] = 0.0
            elif use_pull:
                out[i] = rows[0, i] * g0 + rows[1, i] * g1 + pull[i] - (rows[0, i] * h0 + rows[1, i] * h1)
            else:
                out[i] = rows[0, i] * g0 + rows[1, i] * g1
        return
    mask = free.astype(np.float64)
    Jf = J * mask  # zero columns for the clamped units: their rows of J^+ are 0
    inv = inverse(Jf, damping)
    out[:] = inv @ e
    if use_pull:
        pf = pull * mask
        out += pf - inv @ (Jf @ pf)


@numba.njit(cache=True, error_model="numpy", inline="always")
def clamped_step(J: np.ndarray, e: np.ndarray, pull: np.ndarray, use_pull: bool, x: np.ndarray,
                 lower: np.ndarray, upper: np.ndarray, damping: float, free: np.ndarray, rows: np.ndarray,
                 dx: np.ndarray) -> None:
    """The step (:func:`free_step`) with every unit that would leave its bounds clamped out of
    ``J`` and the step recomputed, then ``x + step`` clipped to the bounds: ``dx`` (n,) is the
    clipped point minus ``x``. ``free`` (n,) and ``rows`` (2, n) are work arrays."""
    n = x.shape[0]
    free[:] = True
    for _ in range(n + 1):
        free_step(J, e, pull, use_pull, free, damping, rows, dx)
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


class Workspace(NamedTuple):
    """The work arrays of :func:`iterate` (dof units, m target components): the posture, the
    line search's candidate, the step, the pull, the free units, the rows of
    :func:`orthogonal_rows`, and at the posture and at the
    candidate ``y``, ``J`` and the residual, with the kinematics' own (:func:`robots.compiled.scratch`)."""

    x: np.ndarray
    candidate: np.ndarray
    dx: np.ndarray
    pull: np.ndarray
    free: np.ndarray
    rows: np.ndarray
    y: np.ndarray
    J: np.ndarray
    r: np.ndarray
    y_try: np.ndarray
    J_try: np.ndarray
    r_try: np.ndarray
    poses: np.ndarray
    units: np.ndarray


@numba.njit(cache=True, error_model="numpy")
def workspace(k: Kinematics, m: int) -> Workspace:
    """A :class:`Workspace` for the kinematics ``k`` and ``m`` target components."""
    dof = k.scale.shape[0]
    poses, units = scratch(k)
    return Workspace(np.empty(dof), np.empty(dof), np.empty(dof), np.empty(dof), np.empty(dof, dtype=np.bool_),
                     np.empty((2, dof)), np.empty(m), np.empty((m, dof)), np.empty(m), np.empty(m), np.empty((m, dof)), np.empty(m),
                     poses, units)


@numba.njit(cache=True, error_model="numpy")
def iterate(k: Kinematics, target: np.ndarray, start: np.ndarray, lower: np.ndarray, upper: np.ndarray,
            max_iterations: int, tolerance: float, damping: float, nullspace_gain: float,
            stall_iterations: int, w: Workspace, path: np.ndarray, errors: np.ndarray) -> tuple[int, float]:
    """Newton iterations from ``start`` (dof,) towards ``y = target`` (target_dim,), in the work
    arrays ``w``.

    The posture after each iteration goes to ``path`` (max_iterations, dof) and its error
    ``|y* - c(x)|`` to ``errors`` (max_iterations,); returns how many there are and the error at
    the last (at ``start`` if there are none). The loop
    stops when the error is within ``tolerance``, when no step of the line search reduces it
    (the posture would not move), or after ``stall_iterations`` iterations in a row that moved it
    without reducing the error.
    """
    dof = start.shape[0]
    x, candidate = w.x, w.candidate
    x[:] = start
    fk_jacobian(k, x, w.y, w.J, w.poses, w.units)
    error = residual(target, w.y, w.r)
    count, stalled = 0, 0
    use_pull = nullspace_gain != 0.0
    for _ in range(max_iterations):
        if error <= tolerance or stalled >= stall_iterations:
            break
        if use_pull:
            for i in range(dof):
                w.pull[i] = nullspace_gain * (start[i] - x[i])
        clamped_step(w.J, w.r, w.pull, use_pull, x, lower, upper, damping, w.free, w.rows, w.dx)
        t, accepted = 1.0, False
        for _ in range(LINE_SEARCH_HALVINGS):
            for i in range(dof):
                candidate[i] = min(max(x[i] + t * w.dx[i], lower[i]), upper[i])
            fk_jacobian(k, candidate, w.y_try, w.J_try, w.poses, w.units)
            error_try = residual(target, w.y_try, w.r_try)
            if error_try <= error:
                accepted = True
                break
            t *= 0.5
        moved = False
        for i in range(dof):
            moved |= candidate[i] != x[i]
        if not accepted or not moved:
            break  # no step reduces the error: a local minimum or a clamped, unreachable target
        stalled = 0 if error_try < error else stalled + 1
        x[:], w.r[:], w.J[:, :], error = candidate, w.r_try, w.J_try, error_try
        path[count], errors[count] = x, error
        count += 1
    return count, error


@numba.njit(cache=True, error_model="numpy")
def solve_step(k: Kinematics, target: np.ndarray, start: np.ndarray, lower: np.ndarray,
               upper: np.ndarray, max_iterations: int, tolerance: float, damping: float,
               nullspace_gain: float, stall_iterations: int, path: np.ndarray,
               errors: np.ndarray) -> tuple[int, float]:
    """:func:`iterate` in a workspace of its own."""
    return iterate(k, target, start, lower, upper, max_iterations, tolerance, damping, nullspace_gain,
                   stall_iterations, workspace(k, target.shape[0]), path, errors)


@numba.njit(cache=True, error_model="numpy")
def solve_many(k: Kinematics, targets: np.ndarray, starts: np.ndarray, lower: np.ndarray,
               upper: np.ndarray, max_iterations: int, tolerance: float, damping: float,
               nullspace_gain: float, stall_iterations: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`iterate` for each row of ``targets`` (N, target_dim) from its row of ``starts``
    (N, dof), in one workspace: the final postures (N, dof), errors (N,) and iteration counts (N,)."""
    N, dof = starts.shape
    x = starts.copy()
    errors = np.empty(N)
    iterations = np.zeros(N, dtype=np.int64)
    w, path, path_errors = workspace(k, targets.shape[1]), np.empty((max_iterations, dof)), np.empty(max_iterations)
    for i in range(N):
        count, errors[i] = iterate(k, targets[i], starts[i], lower, upper, max_iterations, tolerance,
                                   damping, nullspace_gain, stall_iterations, w, path, path_errors)
        if count:
            x[i] = path[count - 1]
        iterations[i] = count
    return x, errors, iterations
