"""Configurational constraints: the paper's targets as sets, not vectors (eqs. 8-10).

A step's constraint gives each target-space component ``i`` one kind:

=========  ===================================  ==========================
kind       meaning                              ``H_ii`` (eq. 10)
=========  ===================================  ==========================
``eq``     ``c_i(x) = y*_i``                    1
``le``     ``c_i(x) <= y*_i``                   0 where met, else 1
``ge``     ``c_i(x) >= y*_i``                   0 where met, else 1
``range``  ``lo_i <= c_i(x) <= hi_i``           the pair of inequalities
``free``   don't-care                           0
=========  ===================================  ==========================

Every kind is stored as an interval ``[lo_i, hi_i]`` (``eq``: ``lo = hi = y*``; ``le``:
``(-inf, y*]``; ``free``: the whole axis), so that one formula serves all of them: the masked
error vector is ``H (y* - c(x)) = clip(c(x), lo, hi) - c(x)``, with ``y*`` the violated bound for
inequalities and ranges (the paper's "second target vector" for ranges).

Two-endpoint plants may give a *button* instead of a target vector (:class:`ButtonConstraint`):
at every evaluation the button is assigned to the nearest endpoint, whose components become
``eq`` while the other endpoint's are ``free`` (the paper's Manipulator II simulation).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from workbench.errors import TaskError
from workbench.model.arrays import float_array

Kind = Literal["eq", "le", "ge", "range", "free"]
KINDS: tuple[str, ...] = ("eq", "le", "ge", "range", "free")


@dataclass(frozen=True, eq=False)
class TargetConstraint:
    """A configurational constraint on every component of one step's target vector.

    Attributes:
        kinds: One kind per component (``eq``, ``le``, ``ge``, ``range``, ``free``).
        lower: ``lo_i`` of each component's interval, workspace units (``-inf`` where open).
        upper: ``hi_i`` of each component's interval, workspace units (``+inf`` where open).
    """

    kinds: tuple[str, ...]
    lower: np.ndarray  # (k,)
    upper: np.ndarray  # (k,)

    @classmethod
    def build(
        cls,
        target: np.ndarray | list,
        kinds: list[str] | tuple[str, ...] | None = None,
        lower: np.ndarray | list | None = None,
        upper: np.ndarray | list | None = None,
        field: str = "target",
    ) -> TargetConstraint:
        """Build a constraint from a target vector ``y*`` (NaN marks a don't-care).

        Args:
            target: ``y*``, shape ``(k,)``; NaN entries are ``free`` unless ``kinds`` says
                ``range``.
            kinds: One kind per component; by default ``eq`` where the target is a number and
                ``free`` where it is NaN.
            lower, upper: ``(k,)`` interval ends for the ``range`` components (others ignored).
            field: The field name used in error messages.
        """
        y_star = float_array(target, field, (None,), allow_nan=True)
        k = y_star.shape[0]
        if k == 0:
            raise TaskError(f"{field} is empty")
        if kinds is None:
            kinds = ["free" if np.isnan(v) else "eq" for v in y_star]
        kinds = tuple(kinds)
        if len(kinds) != k:
            raise TaskError(f"{field}: {len(kinds)} kinds for {k} components")
        lo = np.full(k, -np.inf)
        hi = np.full(k, np.inf)
        range_lo = None if lower is None else float_array(lower, f"{field}.lower", (k,), allow_nan=True)
        range_hi = None if upper is None else float_array(upper, f"{field}.upper", (k,), allow_nan=True)
        for i, kind in enumerate(kinds):
            where = f"{field}[{i}]"
            if kind not in KINDS:
                raise TaskError(f"{where}: unknown kind {kind!r}; known kinds: {', '.join(KINDS)}")
            if kind == "range":
                if range_lo is None or range_hi is None or np.isnan(range_lo[i]) or np.isnan(range_hi[i]):
                    raise TaskError(f"{where}: a range needs numeric lower and upper values")
                if range_lo[i] > range_hi[i]:
                    raise TaskError(f"{where}: inverted range, lower {range_lo[i]} > upper {range_hi[i]}")
                lo[i], hi[i] = range_lo[i], range_hi[i]
                continue
            if kind == "free":
                continue
            if np.isnan(y_star[i]):
                raise TaskError(f"{where}: kind {kind!r} needs a numeric target, got a don't-care")
            if kind in ("eq", "ge"):
                lo[i] = y_star[i]
            if kind in ("eq", "le"):
                hi[i] = y_star[i]
        return cls(kinds, lo, hi)

    @property
    def dim(self) -> int:
        """Number of target components ``k``."""
        return len(self.kinds)

    @property
    def target(self) -> np.ndarray:
        """``y*`` per component: the target (``eq``), the bound (``le``/``ge``), the mid-point
        (``range``) or NaN (``free``); for display and for feeding back targets."""
        out = np.full(self.dim, np.nan)
        for i, kind in enumerate(self.kinds):
            if kind in ("eq", "ge"):
                out[i] = self.lower[i]
            elif kind == "le":
                out[i] = self.upper[i]
            elif kind == "range":
                out[i] = 0.5 * (self.lower[i] + self.upper[i])
        return out

    def resolve(self, y: np.ndarray) -> TargetConstraint:
        """The constraint in force at achieved ``y``: this one (buttons choose an endpoint)."""
        return self

    def H(self, y: np.ndarray) -> np.ndarray:
        """The diagonal of ``H`` (eq. 10) at achieved target vector ``y``: 1 for ``eq`` and for
        violated inequalities and ranges, 0 for don't-cares and met inequalities. Shape ``(k,)``
        or ``(N, k)`` for batched ``y``."""
        y = np.asarray(y, dtype=float)
        eq = np.array([kind == "eq" for kind in self.kinds])
        violated = (y < self.lower) | (y > self.upper)
        return (eq | violated).astype(float)

    def reference(self, y: np.ndarray) -> np.ndarray:
        """The target vector the error is measured to at ``y``: ``y*`` for ``eq``, the violated
        bound for inequalities and ranges, and ``y`` itself where met or free."""
        return np.clip(np.asarray(y, dtype=float), self.lower, self.upper)

    def residual(self, y: np.ndarray) -> np.ndarray:
        """The masked error vector ``H (y* - c(x))``, workspace units; zero where met."""
        y = np.asarray(y, dtype=float)
        return self.reference(y) - y

    def error(self, y: np.ndarray) -> float | np.ndarray:
        """The step's constraint error ``|H (y* - c(x))|`` (Euclidean), workspace units."""
        return bounded_error(np.asarray(y, dtype=float), self.lower, self.upper)


def bounded_error(y: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """``|clip(y, lower, upper) - y|`` over the last axis: how far ``y`` lies outside the box of a
    :class:`TargetConstraint` (its error), workspace units; the bounds broadcast against ``y``, so
    many steps' boxes, stacked, are measured in one pass."""
    return np.linalg.norm(np.clip(y, lower, upper) - y, axis=-1)


@dataclass(frozen=True, eq=False)
class ButtonConstraint:
    """A button for whichever endpoint is nearest to it (``assign = "closest"``).

    Attributes:
        button: Button position, shape ``(d,)``, workspace units.
        endpoints: Target components of each endpoint, e.g. ``((0, 1), (2, 3))``.
        dim: Number of target components of the plant.
    """

    button: np.ndarray  # (d,)
    endpoints: tuple[tuple[int, ...], ...]
    dim: int
    _choices: tuple[TargetConstraint, ...] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        choices = []
        for group in self.endpoints:
            if len(group) != self.button.shape[0]:
                raise TaskError(f"button has {self.button.shape[0]} coordinates but an endpoint has {len(group)}")
            target = np.full(self.dim, np.nan)
            target[list(group)] = self.button
            choices.append(TargetConstraint.build(target))
        object.__setattr__(self, "_choices", tuple(choices))

    def assigned(self, y: np.ndarray) -> int:
        """Index of the endpoint nearest to the button at achieved ``y``."""
        y = np.asarray(y, dtype=float)
        distances = [np.linalg.norm(y[list(g)] - self.button) for g in self.endpoints]
        return int(np.argmin(distances))

    def choice(self, endpoint: int) -> TargetConstraint:
        """The constraint with the button assigned to ``endpoint`` (others free)."""
        return self._choices[endpoint]

    def resolve(self, y: np.ndarray) -> TargetConstraint:
        """The constraint in force at ``y``: the button on the nearest endpoint, others free."""
        return self.choice(self.assigned(y))

    def H(self, y: np.ndarray) -> np.ndarray:
        return self.resolve(y).H(y)

    def residual(self, y: np.ndarray) -> np.ndarray:
        return self.resolve(y).residual(y)

    def error(self, y: np.ndarray) -> float:
        """Distance from the button to the nearer endpoint, workspace units."""
        return float(self.resolve(y).error(y))


StepConstraint = TargetConstraint | ButtonConstraint


def stacked_boxes(steps: tuple[StepConstraint, ...]) -> tuple[np.ndarray, np.ndarray]:
    """The boxes of ``steps`` stacked ``(E, n, k)``: for each step, the bounds of each
    :class:`TargetConstraint` it may be in force as (itself; a button's one per endpoint), the
    last repeated up to ``E``, the most any step has. A step's error is the least
    :func:`bounded_error` over its boxes (a button's: the distance to the nearer endpoint, as
    :meth:`ButtonConstraint.error`, whose other components are free and add exact zeros)."""
    choices = [
        (step,) if isinstance(step, TargetConstraint) else tuple(map(step.choice, range(len(step.endpoints))))
        for step in steps
    ]
    most = max(len(c) for c in choices)
    padded = [c + c[-1:] * (most - len(c)) for c in choices]
    lower = np.stack([[c.lower for c in each] for each in padded], axis=1)
    upper = np.stack([[c.upper for c in each] for each in padded], axis=1)
    return lower, upper
