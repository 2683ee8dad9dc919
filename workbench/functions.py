"""Constraint functions on the articulatory vector ``x`` itself (the paper's footnote 13).

Besides the plant's forward kinematics, a task may constrain functions of ``x`` directly: picked
components (joint limits such as ``x_3 >= 0``), linear maps ``C x``, or an optimality criterion
such as ``x^T x`` with target 0. Each function has a NumPy value and Jacobian and the same map in
CasADi and Torch, so every method reads the same definition.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import TYPE_CHECKING, Any

import numpy as np

from workbench.arrays import float_array
from workbench.errors import TaskError

if TYPE_CHECKING:
    import casadi
    import torch


class ArticulatoryFunction(ABC):
    """A differentiable ``k(x)``: articulatory ``(dof,)`` to ``(dim,)``."""

    dim: int

    @abstractmethod
    def value(self, x: np.ndarray) -> np.ndarray:
        """``k(x)``, shape ``(dim,)``."""

    @abstractmethod
    def jacobian(self, x: np.ndarray) -> np.ndarray:
        """``dk/dx``, shape ``(dim, dof)``."""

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

    def casadi(self, x: casadi.SX) -> casadi.SX:
        import casadi as ca

        d = x if self.center is None else x - ca.DM(self.center)
        return ca.sumsqr(d)

    def torch(self, x: torch.Tensor) -> torch.Tensor:
        import torch

        d = x if self.center is None else x - torch.as_tensor(self.center, dtype=x.dtype)
        return (d * d).sum(dim=-1, keepdim=True)
