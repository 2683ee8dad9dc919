"""Plants: the maps ``y = c(x)`` from articulatory space to target space that every method reads.

What a method may ask of a plant comes in two parts, :class:`Plant` (the protocol) and
:class:`Capabilities` (what a plant may offer besides), both defined in :mod:`robots.plant`,
the lowest package, whose :class:`robots.Robot` is the first plant to declare capabilities; they
are imported here, where the workbench uses them. A plant declares its capabilities in an
attribute ``capabilities``; a caller asks for them only through :func:`capabilities` (never
``isinstance`` on a plant class or ``hasattr`` on a name), and works without them: a method
takes its general path, or returns a ``failed`` Solution that says which capability it needs.
:func:`check_capabilities` holds each declared capability to the protocol it stands in for.

The paper's manipulators are :class:`robots.Robot` objects (Pinocchio models), which declare
every capability; :class:`LinearPlant` is the paper's linear constraint ``y = C x`` (Figure 1);
:class:`FunctionPlant` wraps any differentiable function with its Jacobian. Neither declares any
capability, and neither does a user's class that implements only the protocol. :func:`load_plant`
turns a task file's ``plant`` entry into one of these.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from robots.plant import NO_CAPABILITIES, Capabilities, Plant
from workbench.errors import PlantError, unknown_name
from workbench.model.arrays import float_array

if TYPE_CHECKING:
    import casadi
    import torch


def capabilities(plant: Plant) -> Capabilities:
    """The capabilities ``plant`` declares (its attribute ``capabilities``), or
    :data:`NO_CAPABILITIES`: the one way to ask what a plant offers beyond :class:`Plant`."""
    declared = getattr(plant, "capabilities", NO_CAPABILITIES)
    if not isinstance(declared, Capabilities):
        kind = type(declared).__name__
        raise PlantError(f"plant {plant.name!r}: capabilities must be a robots.plant.Capabilities, not a {kind}")
    return declared


def length_unit(plant: Plant) -> str:
    """The unit of a plant's lengths, as its figures and summaries name it: metres for a robot
    read from a URDF (whose lengths are metres, by the format's definition: the Panda, the UR5, a
    user's arm), workspace units for the paper's arms (built in code,
    :data:`robots.models.BUILDERS`) and every other plant."""
    from robots.models import BUILDERS

    robot = capabilities(plant).pinocchio
    return "m" if robot is not None and robot.name not in BUILDERS else "workspace units"


def drawable(plant: Plant) -> bool:
    """Whether postures of ``plant`` are drawn as its links (it declares ``link_points``), not
    as each unit's value over the steps."""
    return capabilities(plant).link_points is not None


CHECK_TOLERANCE = 1e-9
"""How far (relative, and absolute in workspace units) :func:`check_capabilities` lets a declared
capability's values stand from the protocol's: rounding, never a different map."""


def postures(plant: Plant, count: int, seed: int = 0) -> np.ndarray:
    """``count`` postures ``(count, dof)`` drawn from ``seed`` uniformly within the plant's
    bounds (an unbounded side 2 from the other, or at -1 and 1)."""
    lower, upper = plant.lower, plant.upper
    low = np.where(np.isfinite(lower), lower, np.where(np.isfinite(upper), upper - 2.0, -1.0))
    high = np.where(np.isfinite(upper), upper, low + 2.0)
    return np.random.default_rng(seed).uniform(low, high, (count, plant.dof))


def check_capabilities(plant: Plant, count: int = 16, seed: int = 0) -> None:
    """:class:`PlantError` naming the first capability ``plant`` declares that disagrees with
    the protocol, at ``count`` :func:`postures` drawn from ``seed``. Declaring a capability on a
    plant of your own? Call this in your tests, as the workbench's do for its plants."""
    declared = capabilities(plant)
    lower, upper = plant.lower, plant.upper
    x = postures(plant, count, seed)
    y, J = np.asarray(plant.fk(x)), np.asarray(plant.jacobian(x))

    def agree(what: str, got: Any, expected: np.ndarray) -> None:
        got = np.asarray(got, dtype=float)
        if got.shape != expected.shape:
            raise PlantError(f"plant {plant.name!r}: {what} has shape {got.shape}, not the protocol's {expected.shape}")
        if not np.allclose(got, expected, rtol=CHECK_TOLERANCE, atol=CHECK_TOLERANCE):
            off = np.max(np.abs(got - expected))
            raise PlantError(f"plant {plant.name!r}: {what} differs from the protocol's by up to {off:.3g}")

    if declared.batch_fk is not None:
        batch = declared.batch_fk(x)
        agree("batch_fk", batch, y)
        if not np.array_equal(np.stack([declared.batch_fk(row[None])[0] for row in x]), batch):
            raise PlantError(f"plant {plant.name!r}: batch_fk gives a row other bits alone than in its batch")
    if declared.fk_jacobian is not None:
        for row, y_n, J_n in zip(x, y, J):
            got_y, got_J = declared.fk_jacobian(row)
            if not (np.array_equal(got_y, y_n) and np.array_equal(got_J, J_n)):
                raise PlantError(f"plant {plant.name!r}: fk_jacobian is not fk and jacobian bit for bit at x = {row}")
    if declared.compiled is not None:
        from robots.compiled import fk_jacobian, scratch

        compiled_y, compiled_J, work = np.empty_like(y), np.empty_like(J), scratch(declared.compiled)
        for n, row in enumerate(x):
            fk_jacobian(declared.compiled, row, compiled_y[n], compiled_J[n], *work)
        agree("compiled's fk", compiled_y, y)
        agree("compiled's jacobian", compiled_J, J)
    if declared.articulation is not None:
        q = declared.articulation.to_joint(x)
        agree("articulation.to_joint", q, plant.to_joint(x))
        joint_fk = declared.casadi_joint_fk()
        agree("casadi_joint_fk", np.stack([np.asarray(joint_fk(q_n)).ravel() for q_n in q]), y)
    if declared.link_points is not None:
        for row, y_n in zip(x, y):
            lines = declared.link_points(row)
            if len(lines) != len(plant.endpoints) or min(len(rows) for rows in plant.endpoints) < 2:
                raise PlantError(
                    f"plant {plant.name!r}: link_points gives {len(lines)} polylines for "
                    f"{len(plant.endpoints)} endpoints (each of two or more components)"
                )
            for line, rows in zip(lines, plant.endpoints):
                agree("link_points' last point", np.asarray(line)[-1], y_n[list(rows)])
    if declared.pinocchio is not None:
        robot = declared.pinocchio
        agree("pinocchio's bounds", np.stack([robot.lower, robot.upper]), np.stack([lower, upper]))
        agree("pinocchio's fk", robot.fk(x), y)
        agree("pinocchio's to_joint", robot.to_joint(x), plant.to_joint(x))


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
            ``{urdf = "arm.urdf", frames = ["tool0"], coords = "xyz"}``, a registered robot with
            other components ``{robot = "panda", coords = "x y z Zz"}`` (see
            :data:`robots.robot.COMPONENTS`), or
            ``{linear = [[1, 1, 0], [0, 1, 1]], lower = 0.0, upper = 1.0}``, or a plant object.
        base_dir: Folder that relative URDF paths are taken from (the task file's folder).
    """
    import robots

    if isinstance(spec, Plant):
        return spec
    if isinstance(spec, str):
        _check_robot(spec)
        return robots.load(spec)
    if not isinstance(spec, dict):
        raise PlantError(f"plant must be a name or a table, got {spec!r}")
    if "linear" in spec:
        _only_keys(spec, {"linear", "lower", "upper", "name"})
        return LinearPlant(
            spec["linear"], spec.get("lower", -np.inf), spec.get("upper", np.inf), name=str(spec.get("name", "linear"))
        )
    if "robot" in spec:
        _only_keys(spec, {"robot", "coords"})
        name = spec["robot"]
        _check_robot(name)
        try:
            return robots.load(name, coords=_coords(spec.get("coords")))
        except robots.RobotError as error:
            raise PlantError(f"plant.coords: {error}") from None
    if "urdf" in spec:
        _only_keys(spec, {"urdf", "frames", "coords", "name"})
        path = Path(str(spec["urdf"]))
        if base_dir is not None and not path.is_absolute():
            path = base_dir / path
        frames = spec.get("frames")
        if not isinstance(frames, list) or not frames or not all(isinstance(f, str) for f in frames):
            raise PlantError("plant.frames must be a non-empty list of frame names")
        try:
            coords = _coords(spec.get("coords")) or "xyz"
            return robots.from_urdf(path, frames=frames, coords=coords, name=spec.get("name"))
        except robots.RobotError as error:
            raise PlantError(f"plant.urdf: {error}") from None
    raise PlantError("plant table must have a 'linear', 'robot' or 'urdf' key")


def _check_robot(name: Any) -> None:
    """A :class:`PlantError` unless ``name`` is a registered robot (:func:`robots.available`) or
    one of example-robot-data's that can be loaded here (``erd:NAME``, :mod:`robots.example_robots`:
    the package installed, the name known)."""
    import robots
    from robots import example_robots

    if isinstance(name, str) and name.startswith(example_robots.PREFIX):
        try:
            example_robots.description(name)
        except robots.RobotError as error:
            raise PlantError(f"plant: {error}") from None
    elif not isinstance(name, str) or name not in robots.available():
        raise unknown_name("plant", name, robots.available())


def _coords(value: Any) -> str | list[str] | None:
    """A task file's ``coords``: ``"xyz"``, ``"x y z Zz"`` or a list of component names; the
    robot checks the names."""
    if value is None or isinstance(value, str) or (isinstance(value, list) and all(isinstance(c, str) for c in value)):
        return value
    raise PlantError(f"plant.coords must be a string or a list of component names, got {value!r}")


def _only_keys(spec: dict, allowed: set[str]) -> None:
    extra = sorted(set(spec) - allowed)
    if extra:
        raise PlantError(f"plant has unknown key {extra[0]!r}; allowed: {', '.join(sorted(allowed))}")
