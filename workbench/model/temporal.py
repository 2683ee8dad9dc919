"""The temporal constraint of eq. (12), in one home: its value for the metrics, its descent for
the learner's eq. (13).

For a sequence performed as ``x_1 .. x_n`` (articulatory units) the task's temporal constraint
(:class:`~workbench.model.task.Smoothness`) is::

    I = 1/2 sum_i (d_i - d_{i-1})^T Lambda G (d_i - d_{i-1})  +  gamma sum_i |x_i - x0|^2

with ``d`` the smoothness domain (``d = x``, or joint coordinates ``q(x)``), the sum over
``i = 2..n`` and, where the caller asks for it, the closing step ``d_1 - d_n`` of a cyclic
sequence. Every function takes one performance ``(n, dof)`` or stacked ones ``(..., n, dof)``.

- :func:`differences` is the one place where steps ``x_i - x_{i-1}`` are formed: the metrics'
  smoothness, the task's ``I`` and the learner's descent all take it.
- :func:`smoothness` is the comparison metric: identity weighting, closing step for cyclic
  sequences, whatever the task's own ``Lambda``.
- :func:`temporal_value` is ``I`` (the metrics' ``objective`` takes it; ``trajopt`` writes the same
  sum in CasADi and is tested against it) and :func:`temporal_descent` is ``-dI/dx_i``, the
  smoothness bracket of eq. (13) (see :mod:`methods.sequential_network.eq13`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from workbench.model.plants import capabilities

if TYPE_CHECKING:
    from workbench.model.task import Task


def differences(x: np.ndarray, cyclic: bool) -> np.ndarray:
    """Successive differences ``x_i - x_{i-1}`` (``i = 2..n``) of ``x`` (..., n, d), followed by the
    closing step ``x_1 - x_n`` if ``cyclic``: (..., n - 1, d), or (..., n, d) with the closing step."""
    steps = np.diff(x, axis=-2)
    if cyclic and x.shape[-2] > 1:
        steps = np.concatenate([steps, x[..., :1, :] - x[..., -1:, :]], axis=-2)
    return steps


def step_lengths(x: np.ndarray, cyclic: bool) -> np.ndarray:
    """``|x_i - x_{i-1}|`` of every step of ``x`` (..., n, d), as :func:`differences` orders them:
    (..., n - 1), or (..., n) with the closing step."""
    return np.linalg.norm(differences(x, cyclic), axis=-1)


def smoothness(x: np.ndarray, cyclic: bool) -> np.ndarray:
    """``1/2 sum_i |x_i - x_{i-1}|^2`` of ``x`` (..., n, dof): shape ``x.shape[:-2]``. Identity
    weighting, the closing step if ``cyclic``; articulatory units squared."""
    return 0.5 * np.sum(differences(x, cyclic) ** 2, axis=(-2, -1))


def domain(task: Task, x: np.ndarray) -> np.ndarray:
    """The smoothness domain ``d(x)`` at ``x`` (..., n, dof): ``x`` itself in the articulatory
    domain, joint coordinates in the joint domain."""
    if task.smoothness.domain != "joint":
        return x
    return task.plant.to_joint(x.reshape(-1, x.shape[-1])).reshape(x.shape)


def domain_slope(task: Task, x: np.ndarray) -> np.ndarray | None:
    """The elementwise derivative ``dd/dx`` of :func:`domain` at ``x`` (an articulation map acts
    unit by unit), or ``None`` for the identity: the articulatory domain, or a plant without an
    articulation (whose joint coordinates are ``x``)."""
    articulation = capabilities(task.plant).articulation if task.smoothness.domain == "joint" else None
    return None if articulation is None else articulation.dq_dx(x.reshape(-1, x.shape[-1])).reshape(x.shape)


def temporal_value(task: Task, x: np.ndarray, cyclic: bool) -> np.ndarray:
    """``I`` of ``x`` (..., n, dof): shape ``x.shape[:-2]``, with ``Lambda G`` as the task gives
    it and the closing step if ``cyclic``."""
    spec = task.smoothness
    steps = differences(domain(task, x), cyclic)
    total = 0.5 * np.einsum("...ni,ij,...nj->...", steps, spec.matrix(task.plant.dof), steps)
    if spec.posture_weight > 0:
        total = total + spec.posture_weight * np.sum((x - spec.posture) ** 2, axis=(-2, -1))
    return total


def temporal_descent(task: Task, x: np.ndarray, cyclic: bool) -> np.ndarray:
    """``-dI/dx_i`` at ``x`` (..., n, dof), the same shape: per step ``i``
    ``Lambda G (d_{i+1} - d_i) - Lambda G (d_i - d_{i-1})`` (the terms that do not exist dropped,
    or wrapped round with the closing step if ``cyclic``), times ``dd/dx`` in the joint domain,
    minus the posture term's ``2 gamma (x_i - x0)``. ``Lambda G`` enters by its symmetric part."""
    spec = task.smoothness
    d, slope = domain(task, x), domain_slope(task, x)
    M = spec.matrix(task.plant.dof)
    symmetric = 0.5 * (M + M.T)
    steps = differences(d, cyclic)
    weighted = steps if np.array_equal(symmetric, np.eye(len(M))) else steps @ symmetric  # Lambda G (d_i - d_{i-1})
    if cyclic and x.shape[-2] > 1:  # step k joins x_k and x_{k+1}, the last x_n and x_1
        descent = weighted - np.roll(weighted, 1, axis=-2)
    else:
        pad = [(0, 0)] * (x.ndim - 2)
        descent = np.pad(weighted, [*pad, (0, 1), (0, 0)]) - np.pad(weighted, [*pad, (1, 0), (0, 0)])
    if slope is not None:
        descent = descent * slope
    if spec.posture_weight > 0:
        descent = descent - 2 * spec.posture_weight * (x - spec.posture)
    return descent
