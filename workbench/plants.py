"""Plants: the maps ``y = c(x)`` from articulatory space to target space that every method reads.

A plant is anything with the attributes of :class:`Plant`. The paper's manipulators are
:class:`robots.Robot` objects (Pinocchio models); :class:`LinearPlant` is the paper's linear
constraint ``y = C x`` (Figure 1); :class:`FunctionPlant` wraps any differentiable function with
its Jacobian. :func:`load_plant` turns a task file's ``plant`` entry into one of these.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import numpy as np

from workbench.arrays import float_array
from workbench.errors import PlantError, unknown_name

if TYPE_CHECKING:
    import casadi
    import torch


@runtime_checkable
class Plant(Protocol):
    """What a method may ask of a plant.

    Attributes:
        name: A short name for tables and figures.
        dof: Number of articulatory units ``x`` (the paper's articulatory space).
        target_dim: Number of target-space components ``y``.
        lower: Articulatory lower bounds, shape ``(dof,)``.
        upper: Articulatory upper bounds, shape ``(dof,)``.
        endpoints: Target-space component indices of each endpoint, e.g. ``((0, 1), (2, 3))``
            for the two-armed manipulator; one group holding every component for other plants.
    """

    name: str
    dof: int
    target_dim: int
    lower: np.ndarray
    upper: np.ndarray
    endpoints: tuple[tuple[int, ...], ...]

    def fk(self, x: np.ndarray) -> np.ndarray:
        """``y = c(x)``: ``(dof,) -> (target_dim,)``, or batched ``(N, dof) -> (N, target_dim)``."""

    def jacobian(self, x: np.ndarray) -> np.ndarray:
        """``dy/dx``: ``(dof,) -> (target_dim, dof)``, or batched ``(N, target_dim, dof)``."""

    def to_joint(self, x: np.ndarray) -> np.ndarray:
        """Joint coordinates ``q`` of articulatory ``x`` (identity for plants without joints)."""

    def casadi_fk(self) -> casadi.Function:
        """A CasADi function ``x -> y`` for symbolic derivatives."""

    def torch_fk(self, x: torch.Tensor) -> torch.Tensor:
        """A batched differentiable ``x (..., dof) -> y (..., target_dim)``."""


def _bounds(value: Any, dof: int, field: str) -> np.ndarray:
    array = float_array(value, field, allow_inf=True, error=PlantError)
    if array.ndim == 0:
        array = np.full(dof, float(array))
    if array.shape != (dof,):
        raise PlantError(f"{field} must be a number or have {dof} entries, got shape {array.shape}")
    return array


class _Bounded:
    """Shared construction of the articulatory bounds of the non-robot plants."""

    def __init__(self, name: str, dof: int, target_dim: int, lower: Any, upper: Any) -> None:
        self.name = name
        self.dof = dof
        self.target_dim = target_dim
        self.lower = _bounds(lower, dof, "plant.lower")
        self.upper = _bounds(upper, dof, "plant.upper")
        if np.any(self.lower > self.upper):
            raise PlantError("plant.lower must not exceed plant.upper")
        self.endpoints = (tuple(range(target_dim)),)

    def to_joint(self, x: np.ndarray) -> np.ndarray:
        """Identity: these plants have no joints, so joint and articulatory coordinates agree."""
        return np.asarray(x, dtype=float)

    def _check_x(self, x: Any) -> np.ndarray:
        array = float_array(x, "x", error=PlantError)
        if array.ndim not in (1, 2) or array.shape[-1] != self.dof:
            raise PlantError(f"x must have shape ({self.dof},) or (N, {self.dof}), got {array.shape}")
        return array


class LinearPlant(_Bounded):
    """The linear constraint plant ``y = C x`` of the paper's Figure 1.

    Args:
        C: Constraint matrix, shape ``(target_dim, dof)``; its rows are the vectors ``c_i``.
        lower: Articulatory lower bound, a number or ``(dof,)``.
        upper: Articulatory upper bound, a number or ``(dof,)``.
    """

    def __init__(self, C: Any, lower: Any = -np.inf, upper: Any = np.inf, name: str = "linear"):
        matrix = float_array(C, "plant.linear", (None, None), error=PlantError)
        if matrix.size == 0:
            raise PlantError("plant.linear must have at least one row and one column")
        self.C = matrix  # (target_dim, dof)
        super().__init__(name, matrix.shape[1], matrix.shape[0], lower, upper)

    def fk(self, x: np.ndarray) -> np.ndarray:
        """``C x`` row by row (each row's sum of products in the same order, whatever the batch)."""
        return np.sum(self._check_x(x)[..., None, :] * self.C, axis=-1)

    def jacobian(self, x: np.ndarray) -> np.ndarray:
        array = self._check_x(x)
        if array.ndim == 1:
            return self.C.copy()
        return np.broadcast_to(self.C, (array.shape[0], *self.C.shape)).copy()

    def casadi_fk(self) -> casadi.Function:
        import casadi as ca

        x = ca.SX.sym("x", self.dof)
        return ca.Function("fk", [x], [ca.mtimes(ca.DM(self.C), x)], ["x"], ["y"])

    def torch_fk(self, x: torch.Tensor) -> torch.Tensor:
        import torch

        return x @ torch.as_tensor(self.C, dtype=x.dtype, device=x.device).T


class FunctionPlant(_Bounded):
    """Any differentiable plant given as Python callables.

    Args:
        fk: ``x (dof,) -> y (target_dim,)`` in NumPy.
        jacobian: ``x (dof,) -> dy/dx (target_dim, dof)`` in NumPy.
        dof: Number of articulatory units.
        target_dim: Number of target components.
        lower, upper: Articulatory bounds.
        casadi_fk: Optional ``casadi.Function`` of the same map, for methods that need CasADi.
        torch_fk: Optional batched Torch version of the same map, for learners.
    """

    def __init__(
        self,
        fk: Callable[[np.ndarray], np.ndarray],
        jacobian: Callable[[np.ndarray], np.ndarray],
        dof: int,
        target_dim: int,
        lower: Any = -np.inf,
        upper: Any = np.inf,
        *,
        casadi_fk: casadi.Function | None = None,
        torch_fk: Callable[[torch.Tensor], torch.Tensor] | None = None,
        name: str = "function",
    ) -> None:
        super().__init__(name, int(dof), int(target_dim), lower, upper)
        self._fk = fk
        self._jacobian = jacobian
        self._casadi = casadi_fk
        self._torch = torch_fk

    def fk(self, x: np.ndarray) -> np.ndarray:
        array = self._check_x(x)
        if array.ndim == 2:
            return np.stack([self.fk(row) for row in array])
        return float_array(self._fk(array), "plant fk(x)", (self.target_dim,), error=PlantError)

    def jacobian(self, x: np.ndarray) -> np.ndarray:
        array = self._check_x(x)
        if array.ndim == 2:
            return np.stack([self.jacobian(row) for row in array])
        shape = (self.target_dim, self.dof)
        return float_array(self._jacobian(array), "plant jacobian(x)", shape, error=PlantError)

    def casadi_fk(self) -> casadi.Function:
        if self._casadi is None:
            raise PlantError(f"plant {self.name!r} has no CasADi form; pass casadi_fk= to FunctionPlant")
        return self._casadi

    def torch_fk(self, x: torch.Tensor) -> torch.Tensor:
        if self._torch is None:
            raise PlantError(f"plant {self.name!r} has no Torch form; pass torch_fk= to FunctionPlant")
        return self._torch(x)


def load_plant(spec: Any, base_dir: Path | None = None) -> Plant:
    """Build a plant from a task file's ``plant`` entry.

    Args:
        spec: A registered robot name (``"manipulator-1"``), a table
            ``{urdf = "arm.urdf", frames = ["tool0"], coords = "xyz"}`` or
            ``{linear = [[1, 1, 0], [0, 1, 1]], lower = 0.0, upper = 1.0}``, or a plant object.
        base_dir: Folder that relative URDF paths are taken from (the task file's folder).
    """
    import robots

    if isinstance(spec, Plant):
        return spec
    if isinstance(spec, str):
        if spec not in robots.available():
            raise unknown_name("plant", spec, robots.available())
        return robots.load(spec)
    if not isinstance(spec, dict):
        raise PlantError(f"plant must be a name or a table, got {spec!r}")
    if "linear" in spec:
        _only_keys(spec, {"linear", "lower", "upper", "name"})
        return LinearPlant(
            spec["linear"], spec.get("lower", -np.inf), spec.get("upper", np.inf), name=str(spec.get("name", "linear"))
        )
    if "urdf" in spec:
        _only_keys(spec, {"urdf", "frames", "coords", "name"})
        path = Path(str(spec["urdf"]))
        if base_dir is not None and not path.is_absolute():
            path = base_dir / path
        frames = spec.get("frames")
        if not isinstance(frames, list) or not frames or not all(isinstance(f, str) for f in frames):
            raise PlantError("plant.frames must be a non-empty list of frame names")
        try:
            return robots.from_urdf(path, frames=frames, coords=str(spec.get("coords", "xyz")), name=spec.get("name"))
        except robots.RobotError as error:
            raise PlantError(f"plant.urdf: {error}") from None
    raise PlantError("plant table must have a 'linear' or a 'urdf' key")


def _only_keys(spec: dict, allowed: set[str]) -> None:
    extra = sorted(set(spec) - allowed)
    if extra:
        raise PlantError(f"plant has unknown key {extra[0]!r}; allowed: {', '.join(sorted(allowed))}")
