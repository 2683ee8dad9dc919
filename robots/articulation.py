"""Articulation maps: from articulatory units x to joint coordinates q.

The paper's network drives a plant through articulatory units, each in [-1, 1]. Every unit feeds
exactly one joint coordinate through its own monotonic map

    linear:  q_i = offset_i + scale_i * x_i
    asin:    q_i = offset_i + scale_i * asin(x_i)

with ``scale_i != 0``. The paper's manipulators use ``linear`` with scale 0.5 for the base
translations (workspace units) and ``asin`` with scale 1 and offset 0 for the revolute joints
(radians), so every revolute angle lives in [-pi/2, pi/2].

The NumPy methods take one vector (dof,) or a batch (N, dof); the Torch and CasADi methods build the
same map symbolically.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING, Any

import numpy as np

from robots import _checks as checks
from robots.errors import RobotError

if TYPE_CHECKING:
    import casadi
    import torch

KINDS = ("linear", "asin")
"""The unit kinds an articulation supports."""

ASIN_SLACK = 1e-6
"""How far outside [-1, 1] an asin unit may stray (e.g. IPOPT relaxes bounds by 1e-8) before
:meth:`Articulation.to_joint` refuses it; values within the slack are clipped onto [-1, 1]."""

DERIVATIVE_CLIP = 1.0 - 1e-12
""":meth:`Articulation.dq_dx` evaluates an asin unit's derivative 1 / sqrt(1 - x^2) at x clipped
to |x| <= DERIVATIVE_CLIP, so it stays finite (at most about 7.1e5 * scale) at the bounds."""


@dataclass(frozen=True)
class Articulation:
    """Per-unit maps q = offset + scale * f(x), f the identity ("linear") or asin ("asin").

    Attributes:
        kinds: One of :data:`KINDS` per articulatory unit.
        scale: Per-unit scale, nonzero: joint units (workspace units or radians) per unit of f(x).
        offset: Per-unit offset, in joint units.
    """

    kinds: tuple[str, ...]
    scale: tuple[float, ...]
    offset: tuple[float, ...]

    def __post_init__(self) -> None:
        kinds = tuple(str(kind) for kind in self.kinds)
        scale = tuple(float(s) for s in self.scale)
        offset = tuple(float(o) for o in self.offset)
        if not len(kinds) == len(scale) == len(offset):
            raise RobotError(
                f"an articulation needs as many scales and offsets as kinds; got {len(kinds)} "
                f"kinds, {len(scale)} scales and {len(offset)} offsets."
            )
        for i, kind in enumerate(kinds):
            if kind not in KINDS:
                raise RobotError(f"unit {i} has unknown kind {kind!r}; the kinds are {KINDS}.")
        if not all(np.isfinite(s) and s != 0.0 for s in scale):
            raise RobotError(f"every articulation scale must be finite and nonzero; got {scale}.")
        if not all(np.isfinite(o) for o in offset):
            raise RobotError(f"every articulation offset must be finite; got {offset}.")
        object.__setattr__(self, "kinds", kinds)
        object.__setattr__(self, "scale", scale)
        object.__setattr__(self, "offset", offset)

    # ----------------------------------------------------------------------------- constructors

    @classmethod
    def linear(cls, scale: Sequence[float], offset: float | Sequence[float] = 0.0) -> Articulation:
        """Linear units q = offset + scale * x, one per entry of ``scale``."""
        scale = tuple(np.atleast_1d(np.asarray(scale, dtype=float)))
        offset = tuple(np.broadcast_to(np.asarray(offset, dtype=float), (len(scale),)))
        return cls(("linear",) * len(scale), scale, offset)

    @classmethod
    def asin(cls, dof: int) -> Articulation:
        """``dof`` units q = asin(x), the paper's sine-coded joint angles (radians)."""
        return cls(("asin",) * dof, (1.0,) * dof, (0.0,) * dof)

    @classmethod
    def linear_from_limits(cls, lower_q: Sequence[float], upper_q: Sequence[float]) -> Articulation:
        """Linear units mapping x in [-1, 1] onto the joint interval [lower_q, upper_q]."""
        lower = np.atleast_1d(np.asarray(lower_q, dtype=float))
        upper = np.atleast_1d(np.asarray(upper_q, dtype=float))
        if lower.shape != upper.shape or not np.all(lower < upper):
            raise RobotError(
                f"joint limits need lower < upper, unit by unit; got lower {lower.tolist()} and upper {upper.tolist()}."
            )
        return cls.linear(0.5 * (upper - lower), 0.5 * (upper + lower))

    @classmethod
    def concatenate(cls, *parts: Articulation) -> Articulation:
        """The articulation whose units are those of ``parts``, in order."""
        return cls(
            sum((p.kinds for p in parts), ()),
            sum((p.scale for p in parts), ()),
            sum((p.offset for p in parts), ()),
        )

    # ------------------------------------------------------------------------------ dimensions

    @property
    def dof(self) -> int:
        """Number of articulatory units (= joint coordinates)."""
        return len(self.kinds)

    # ------------------------------------------------------------------------------------ NumPy

    def joint_limits(self, lower_x: np.ndarray, upper_x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The joint interval (lower_q, upper_q) onto which the box [lower_x, upper_x] maps.

        Each map is monotonic, so the interval's ends are the images of the box's ends, swapped
        where the scale is negative.
        """
        ends = np.stack([self.to_joint(lower_x), self.to_joint(upper_x)])
        return ends.min(axis=0), ends.max(axis=0)

    def to_joint(self, x: np.ndarray, check: bool = True) -> np.ndarray:
        """Joint coordinates q = offset + scale * f(x), shape of x ((dof,) or (N, dof)).

        Raises RobotError if an asin unit lies outside [-1, 1] by more than :data:`ASIN_SLACK`.
        ``check=False`` skips that and the shape and finiteness checks, for a solver's iterates
        that are float arrays kept within the bounds; the value is the same.
        """
        if check:
            x = self._check(x, "x")
            outside = self._asin_mask & (np.abs(x) > 1.0 + ASIN_SLACK)
            if outside.any():
                first = tuple(np.argwhere(outside)[0])
                raise RobotError(
                    f"articulatory unit {first[-1]} is asin-coded, so it must lie in [-1, 1]; got {x[first]:.12g}."
                )
        f = np.where(self._asin_mask, np.arcsin(np.minimum(np.maximum(x, -1.0), 1.0)), x)  # = np.clip, faster
        return self._offset + self._scale * f

    def to_articulatory(self, q: np.ndarray) -> np.ndarray:
        """Articulatory units x = f^-1((q - offset) / scale), f^-1 the identity or sin.

        The inverse of :meth:`to_joint` on the maps' ranges; for an asin unit with scale 1 and
        offset 0 it is x = sin(q), defined for every angle.
        """
        u = (self._check(q, "q") - self._offset) / self._scale
        return np.where(self._asin_mask, np.sin(u), u)

    def dq_dx(self, x: np.ndarray, check: bool = True) -> np.ndarray:
        """Diagonal of the Jacobian dq/dx, shaped like x.

        ``scale`` for linear units and ``scale / sqrt(1 - x^2)`` for asin units, with x clipped to
        |x| <= :data:`DERIVATIVE_CLIP` so that the value stays finite at the bounds.
        ``check=False`` skips the input checks, as in :meth:`to_joint`.
        """
        x = np.minimum(np.maximum(self._check(x, "x") if check else x, -DERIVATIVE_CLIP), DERIVATIVE_CLIP)
        return self._scale * np.where(self._asin_mask, 1.0 / np.sqrt(1.0 - x**2), 1.0)

    # ------------------------------------------------------------------------ symbolic backends

    def torch_to_joint(self, x: torch.Tensor) -> torch.Tensor:
        """:meth:`to_joint` for a Torch tensor x (..., dof); differentiable, dtype kept.

        asin units give NaN outside [-1, 1] (no clipping, so gradients stay exact inside).
        """
        import torch

        units = [
            o + s * (torch.asin(x[..., i]) if kind == "asin" else x[..., i])
            for i, (kind, s, o) in enumerate(zip(self.kinds, self.scale, self.offset))
        ]
        return torch.stack(units, dim=-1)

    def casadi_to_joint(self, x: casadi.SX | casadi.MX) -> casadi.SX | casadi.MX:
        """:meth:`to_joint` for a CasADi column x (dof, 1), SX or MX; returns (dof, 1)."""
        import casadi

        units = [
            o + s * (casadi.asin(x[i]) if kind == "asin" else x[i])
            for i, (kind, s, o) in enumerate(zip(self.kinds, self.scale, self.offset))
        ]
        return casadi.vertcat(*units)

    def casadi_to_articulatory(self, q: casadi.SX | casadi.MX) -> casadi.SX | casadi.MX:
        """:meth:`to_articulatory` for a CasADi column q (dof, 1): x = f^-1((q - offset) / scale),
        smooth for every q (sin for asin units)."""
        import casadi

        units = [
            (casadi.sin((q[i] - o) / s) if kind == "asin" else (q[i] - o) / s)
            for i, (kind, s, o) in enumerate(zip(self.kinds, self.scale, self.offset))
        ]
        return casadi.vertcat(*units)

    # ---------------------------------------------------------------------------------- private

    @cached_property
    def _scale(self) -> np.ndarray:
        return np.asarray(self.scale)

    @cached_property
    def _offset(self) -> np.ndarray:
        return np.asarray(self.offset)

    @cached_property
    def _asin_mask(self) -> np.ndarray:
        return np.asarray([kind == "asin" for kind in self.kinds], dtype=bool)

    def _check(self, values: Any, name: str) -> np.ndarray:
        return checks.configuration(values, self.dof, name)
