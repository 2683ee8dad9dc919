"""The plant protocol and the capabilities a plant may declare: what a method may ask of a plant.

- :class:`Plant`, the protocol every plant implements: its dimensions, bounds and endpoints,
  ``fk``, ``jacobian``, ``to_joint``, ``casadi_fk`` and ``torch_fk``. A method may use these on
  any plant.
- :class:`Capabilities`, what a plant may offer besides: a vectorised ``batch_fk``, ``y`` and
  its Jacobian in one pass (``fk_jacobian``), compiled kinematics for Numba loops
  (``compiled``), a joint-space map (``articulation`` with ``casadi_joint_fk``), polylines for
  drawing (``link_points``), and the Pinocchio model behind it (``pinocchio``).

They are defined here, in the lowest package, because :class:`robots.Robot` is the first plant
that declares capabilities: the workbench (:mod:`workbench.model.plants`) builds its own plants
on them and asks for capabilities through its ``capabilities()``, and ``robots`` never imports
the workbench.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol, runtime_checkable

import numpy as np

from robots.errors import RobotError

if TYPE_CHECKING:
    import casadi
    import torch

    from robots.articulation import Articulation
    from robots.compiled import Kinematics
    from robots.robot import Robot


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


@dataclass(frozen=True)
class Capabilities:
    """What a plant offers beyond :class:`Plant`; a field is ``None`` unless the plant declares it.

    Each capability is an equal, faster or richer form of something the protocol already gives,
    and :func:`workbench.model.plants.check_capabilities` holds it to that (at random postures within the bounds).

    Attributes:
        batch_fk: ``fk`` over a batch, ``(N, dof) -> (N, target_dim)`` (and ``(dof,) ->
            (target_dim,)``), vectorised where ``fk`` loops: equal to ``fk`` to
            :data:`workbench.model.plants.CHECK_TOLERANCE` and each row the same bits whatever batch it is in (the
            learner's seeds share batches). The learner's plant calls use it.
        fk_jacobian: ``x (dof,) -> (y, dy/dx)`` in one pass, equal bit for bit to ``fk(x)`` and
            ``jacobian(x)``; ``x`` is a solver's iterate (finite, within the bounds), so the plant
            need not check it. The per-step methods' equality rows use it
            (:class:`workbench.measure.residuals.EqualityRows`).
        compiled: The plant's planar kinematics as the arrays of
            :class:`robots.compiled.Kinematics`, whose Numba ``fk_jacobian`` equals ``fk`` and
            ``jacobian`` to :data:`workbench.model.plants.CHECK_TOLERANCE`: the pseudoinverse's compiled Newton loop
            (:mod:`methods.newton`) runs on it.
        articulation: The map from ``x`` to joint coordinates ``q`` (:class:`robots.Articulation`,
            its ``to_joint`` equal to the plant's), declared with ``casadi_joint_fk``: ``trajopt``
            then optimises ``q``, and a joint-domain smoothness uses its ``dq/dx``.
        casadi_joint_fk: ``() -> casadi.Function``, ``q -> y``: ``fk`` in joint coordinates.
        link_points: ``x (dof,) -> [polyline (k, len(endpoint)) per endpoint]``, the links to
            draw, in the target's components, each polyline ending at its endpoint's ``y``
            (at least two components). Figures draw postures with it, units over steps without.
        pinocchio: The plant as a :class:`robots.Robot` (its Pinocchio ``model``, ``frames``,
            ``coords``, joint limits), with the plant's ``fk``, bounds and ``to_joint``: the peer
            methods (``pink``, ``rtb-lm``) build their solvers on the model.
    """

    batch_fk: Callable[[np.ndarray], np.ndarray] | None = None
    fk_jacobian: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]] | None = None
    compiled: Kinematics | None = None
    articulation: Articulation | None = None
    casadi_joint_fk: Callable[[], casadi.Function] | None = None
    link_points: Callable[[np.ndarray], list[np.ndarray]] | None = None
    pinocchio: Robot | None = None

    def __post_init__(self) -> None:
        if (self.articulation is None) != (self.casadi_joint_fk is None):
            raise RobotError("a plant declares articulation and casadi_joint_fk together, or neither")


NO_CAPABILITIES = Capabilities()
"""What a plant without a ``capabilities`` attribute offers: the protocol alone."""
