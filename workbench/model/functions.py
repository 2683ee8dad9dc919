"""Constraint functions on the articulatory vector ``x`` itself (the paper's footnote 13).

Besides the plant's forward kinematics, a task may constrain functions of ``x`` directly: picked
components (joint limits such as ``x_3 >= 0``), linear maps ``C x``, or an optimality criterion
such as ``x^T x`` with target 0. Each function has a NumPy value and Jacobian and the same map in
CasADi and Torch, so every method reads the same definition.

The contract is per posture: ``value`` and ``jacobian`` take one posture ``(dof,)``. A method that
holds a batch of postures calls :meth:`ArticulatoryFunction.values` and
:meth:`ArticulatoryFunction.jacobians`, which loop over the rows by default and which the built-in
functions override, vectorised, with the same numbers. :func:`check_function` holds a function's
value, Jacobian and CasADi form to each other; a :class:`~workbench.model.task.Task` calls it on every
function that is not one of the built-ins.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import TYPE_CHECKING, Any

import numpy as np

from workbench.errors import TaskError
from workbench.model.arrays import float_array

if TYPE_CHECKING:
    import casadi
    import torch


class ArticulatoryFunction(ABC):
    """A differentiable ``k(x)``: articulatory ``(dof,)`` to ``(dim,)``.

    One contract, per posture: :meth:`value` and :meth:`jacobian` receive one posture ``(dof,)``
    and nothing else. Per posture because that is how a function is written down (and how its
    CasADi form reads, one column ``x``), so a user's function needs no broadcasting to be
    correct; batches go through :meth:`values` and :meth:`jacobians`, whose default loops over
    the rows and which a function may override, vectorised, when it is used on many postures
    (the built-ins do). An override must give the loop's numbers; :func:`check_function` holds
    it to them.
    """

    dim: int

    @abstractmethod
    def value(self, x: np.ndarray) -> np.ndarray:
        """``k(x)`` at one posture ``x`` ``(dof,)``: shape ``(dim,)``."""

    @abstractmethod
    def jacobian(self, x: np.ndarray) -> np.ndarray:
        """``dk/dx`` at one posture ``x`` ``(dof,)``: shape ``(dim, dof)``."""

    def values(self, X: np.ndarray) -> np.ndarray:
        """``k`` at each row of ``X`` ``(B, dof)``: shape ``(B, dim)`` (by default, :meth:`value` row by row)."""
        X = np.asarray(X, dtype=float)
        return np.stack([np.asarray(self.value(row), dtype=float).reshape(self.dim) for row in X]).reshape(
            len(X), self.dim
        )

    def jacobians(self, X: np.ndarray) -> np.ndarray:
        """``dk/dx`` at each row of ``X`` ``(B, dof)``: shape ``(B, dim, dof)`` (by default,
        :meth:`jacobian` row by row)."""
        X = np.asarray(X, dtype=float)
        return np.stack(
            [np.asarray(self.jacobian(row), dtype=float).reshape(self.dim, X.shape[-1]) for row in X]
        ).reshape(len(X), self.dim, X.shape[-1])

    @abstractmethod
    def casadi(self, x: casadi.SX) -> casadi.SX:
        """``k(x)`` on a CasADi column ``x`` of length ``dof``."""

    @abstractmethod
    def torch(self, x: torch.Tensor) -> torch.Tensor:
        """``k(x)`` batched: ``(..., dof) -> (..., dim)``."""

    def check(self, dof: int, field: str) -> None:
        """Raise :class:`TaskError` naming ``field`` if this function does not fit ``dof``."""


class Components(ArticulatoryFunction):
    """``k(x) = (x_j for j in indices)``: constraints on articulatory units (0-based indices)."""

    def __init__(self, indices: list[int] | tuple[int, ...]) -> None:
        if not indices or not all(isinstance(i, (int, np.integer)) and i >= 0 for i in indices):
            raise TaskError(f"components must be a non-empty list of unit indices >= 0, got {indices!r}")
        self.indices = tuple(int(i) for i in indices)
        self.dim = len(self.indices)

    def check(self, dof: int, field: str) -> None:
        if max(self.indices) >= dof:
            raise TaskError(f"{field}: unit index {max(self.indices)} out of range for {dof} units")

    def value(self, x: np.ndarray) -> np.ndarray:
        return np.asarray(x, dtype=float)[..., list(self.indices)]

    def jacobian(self, x: np.ndarray) -> np.ndarray:
        out = np.zeros((self.dim, np.shape(x)[-1]))
        out[np.arange(self.dim), list(self.indices)] = 1.0
        return out

    def values(self, X: np.ndarray) -> np.ndarray:
        return np.asarray(X, dtype=float)[:, list(self.indices)]

    def jacobians(self, X: np.ndarray) -> np.ndarray:
        B, dof = np.shape(X)
        return np.broadcast_to(self.jacobian(np.zeros(dof)), (B, self.dim, dof)).copy()

    def casadi(self, x: casadi.SX) -> casadi.SX:
        import casadi as ca

        return ca.vertcat(*[x[i] for i in self.indices])

    def torch(self, x: torch.Tensor) -> torch.Tensor:
        return x[..., list(self.indices)]


class LinearMap(ArticulatoryFunction):
    """``k(x) = C x`` with ``C`` of shape ``(dim, dof)`` (the paper's linear constraints)."""

    def __init__(self, C: Any) -> None:
        self.C = float_array(C, "matrix", (None, None))
        self.dim = self.C.shape[0]

    def check(self, dof: int, field: str) -> None:
        if self.C.shape[1] != dof:
            raise TaskError(f"{field}: matrix has {self.C.shape[1]} columns for {dof} units")

    def value(self, x: np.ndarray) -> np.ndarray:
        return np.asarray(x, dtype=float) @ self.C.T

    def jacobian(self, x: np.ndarray) -> np.ndarray:
        return self.C.copy()

    def values(self, X: np.ndarray) -> np.ndarray:
        return np.asarray(X, dtype=float) @ self.C.T

    def jacobians(self, X: np.ndarray) -> np.ndarray:
        return np.broadcast_to(self.C, (len(X), *self.C.shape)).copy()

    def casadi(self, x: casadi.SX) -> casadi.SX:
        import casadi as ca

        return ca.mtimes(ca.DM(self.C), x)

    def torch(self, x: torch.Tensor) -> torch.Tensor:
        import torch

        return x @ torch.as_tensor(self.C, dtype=x.dtype).T


class SquaredDistance(ArticulatoryFunction):
    """``k(x) = (x - x0)^T (x - x0)``: with ``x0 = 0`` the paper's minimum-norm criterion."""

    dim = 1

    def __init__(self, center: Any = None) -> None:
        self.center = None if center is None else float_array(center, "center", (None,))

    def check(self, dof: int, field: str) -> None:
        if self.center is not None and self.center.shape != (dof,):
            raise TaskError(f"{field}: center must have {dof} entries, got {self.center.shape[0]}")

    def _offset(self, x):
        return x if self.center is None else x - self.center

    def value(self, x: np.ndarray) -> np.ndarray:
        d = self._offset(np.asarray(x, dtype=float))
        return np.sum(d * d, axis=-1, keepdims=True)

    def jacobian(self, x: np.ndarray) -> np.ndarray:
        return 2.0 * self._offset(np.asarray(x, dtype=float))[None, :]

    def values(self, X: np.ndarray) -> np.ndarray:
        d = self._offset(np.asarray(X, dtype=float))
        return np.sum(d * d, axis=-1, keepdims=True)

    def jacobians(self, X: np.ndarray) -> np.ndarray:
        return 2.0 * self._offset(np.asarray(X, dtype=float))[:, None, :]

    def casadi(self, x: casadi.SX) -> casadi.SX:
        import casadi as ca

        d = x if self.center is None else x - ca.DM(self.center)
        return ca.sumsqr(d)

    def torch(self, x: torch.Tensor) -> torch.Tensor:
        import torch

        d = x if self.center is None else x - torch.as_tensor(self.center, dtype=x.dtype)
        return (d * d).sum(dim=-1, keepdim=True)


BUILT_IN = (Components, LinearMap, SquaredDistance)
"""The workbench's own functions: checked by its tests, so a task does not check them again."""

CHECK_POSTURES = 5
FD_STEP = 1e-6
FD_TOLERANCE = 1e-5
"""How far (relative to the Jacobian's largest entry, and at least absolute) a Jacobian may stand
from central finite differences of the value with step :data:`FD_STEP`: their error, never a
different derivative."""
AGREE_TOLERANCE = 1e-9
"""How far the batched helpers and the CasADi form may stand from the per-posture value: rounding."""


def check_function(
    fn: ArticulatoryFunction,
    dof: int,
    lower: Any = None,
    upper: Any = None,
    count: int = CHECK_POSTURES,
    seed: int = 0,
    name: str | None = None,
) -> None:
    """Raise :class:`TaskError` naming what disagrees, and by how much, unless ``fn``'s value,
    Jacobian (against central finite differences of the value), batched helpers (``values``,
    ``jacobians``) and CasADi form (if it has one: ``casadi`` not raising ``NotImplementedError``)
    agree at ``count`` postures drawn from ``seed`` within ``lower``/``upper`` (``(dof,)``; an
    unbounded side 2 from the other, or at -1 and 1).

    Also in :mod:`workbench.testing`, the conformance module: call it in the tests of a function
    of your own."""
    who = name or f"function {type(fn).__name__}"
    lower = np.full(dof, -np.inf) if lower is None else np.broadcast_to(np.asarray(lower, dtype=float), (dof,))
    upper = np.full(dof, np.inf) if upper is None else np.broadcast_to(np.asarray(upper, dtype=float), (dof,))
    low = np.where(np.isfinite(lower), lower, np.where(np.isfinite(upper), upper - 2.0, -1.0))
    high = np.where(np.isfinite(upper), upper, low + 2.0)
    X = np.random.default_rng(seed).uniform(low, high, (count, dof))
    dim = fn.dim

    def shaped(what: str, got: Any, shape: tuple[int, ...]) -> np.ndarray:
        got = np.asarray(got, dtype=float)
        if got.shape != shape:
            raise TaskError(f"{who}: {what} has shape {got.shape}, not {shape}")
        if not np.all(np.isfinite(got)):
            raise TaskError(f"{who}: {what} is not finite")
        return got

    def agree(what: str, got: np.ndarray, expected: np.ndarray, tolerance: float) -> None:
        scale = max(1.0, float(np.max(np.abs(expected), initial=0.0)))
        off = float(np.max(np.abs(got - expected), initial=0.0))
        if off > tolerance * scale:
            raise TaskError(f"{who}: {what} by up to {off:.3g} (tolerance {tolerance * scale:.3g})")

    values = np.stack([shaped(f"value at x = {x}", fn.value(x.copy()), (dim,)) for x in X])
    jacobians = np.stack([shaped(f"jacobian at x = {x}", fn.jacobian(x.copy()), (dim, dof)) for x in X])
    for x, J in zip(X, jacobians):
        numeric = np.zeros((dim, dof))
        for j in range(dof):
            up, down = x.copy(), x.copy()
            up[j] += FD_STEP
            down[j] -= FD_STEP
            numeric[:, j] = (np.asarray(fn.value(up), dtype=float) - np.asarray(fn.value(down), dtype=float)) / (
                2 * FD_STEP
            )
        agree(f"jacobian differs from finite differences of value at x = {x}", J, numeric, FD_TOLERANCE)
    agree(
        "values(X) differs from value row by row",
        shaped("values(X)", fn.values(X), (count, dim)),
        values,
        AGREE_TOLERANCE,
    )
    agree(
        "jacobians(X) differs from jacobian row by row",
        shaped("jacobians(X)", fn.jacobians(X), (count, dim, dof)),
        jacobians,
        AGREE_TOLERANCE,
    )
    try:
        import casadi as ca

        column = ca.SX.sym("x", dof)
        form = ca.Function("k", [column], [fn.casadi(column)])
    except (ImportError, NotImplementedError):
        return  # no CasADi form: the methods that need one say so
    symbolic = np.stack([shaped("casadi form", np.asarray(form(x)).reshape(-1), (dim,)) for x in X])
    agree("casadi form differs from value", symbolic, values, AGREE_TOLERANCE)
