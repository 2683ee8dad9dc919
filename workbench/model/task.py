"""Tasks: sets of sequences of configurational constraints, with a temporal constraint.

A :class:`Task` is the one description every method reads (docs/design.md, "The task
model"): a plant ``y = c(x)``; sequences of steps, each with a configurational constraint on
``y``; optional constraints on ``x`` itself and optimality criteria, in force at every step; the
gain matrix ``Gamma``; the temporal constraint (:class:`Smoothness`); and the tolerance that
decides whether a solution is *satisfied*.

The sequential imitation problem (eq. 12) is: meet every configurational constraint and, among
the trajectories that do, prefer the one with the smallest temporal cost
(:func:`workbench.measure.metrics.temporal_cost`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from workbench.errors import TaskError
from workbench.model.arrays import float_array
from workbench.model.constraints import ButtonConstraint, StepConstraint, TargetConstraint
from workbench.model.functions import BUILT_IN, ArticulatoryFunction, check_function
from workbench.model.plants import Plant, postures

DEFAULT_TOLERANCE = 0.01  # workspace units

MAX_MAGNITUDE = 1e150
"""The largest magnitude of a target, a bound or a gain: the square root of float64's largest
number (1.8e308) is 1.34e154, and a sum of such squares over a few components already overflows
(two components of 1.3e154 do), so the limit leaves room for sums over 10^8 components."""


def check_magnitude(value: float, field: str) -> None:
    """Raise :class:`TaskError` naming ``field`` if the number ``value`` is beyond
    :data:`MAX_MAGNITUDE` in magnitude."""
    if abs(value) > MAX_MAGNITUDE:
        raise TaskError(
            f"{field} is {value:g}; it must be at most {MAX_MAGNITUDE:g} in magnitude "
            "(sums of squares beyond it overflow float64)"
        )


MOVING_POSTURES = 4
"""How many postures within the plant's bounds :meth:`Task._check_moves` tries before it calls a
plant's targets unmovable."""


@dataclass(frozen=True, eq=False)
class ArticulatoryConstraint:
    """A hard constraint ``k(x)`` in ``constraint`` at every step (e.g. joint limits on ``x``).

    Its error counts towards *satisfied* like the plant's, in the units of ``k``.
    """

    function: ArticulatoryFunction
    constraint: TargetConstraint

    def __post_init__(self) -> None:
        if self.constraint.dim != self.function.dim:
            raise TaskError(f"constraint has {self.constraint.dim} components for a function of {self.function.dim}")


@dataclass(frozen=True)
class GainSchedule:
    """A gain that anneals to zero over iterations (the paper's treatment of optimality criteria).

    Attributes:
        initial: Gain at iteration 0.
        kind: ``constant``; ``linear`` (``initial * max(0, 1 - t / horizon)``); or
            ``exponential`` (``initial * 0.5 ** (t / horizon)``, ``horizon`` a half-life).
        horizon: Iterations (or trials) over which the gain falls, > 0.
    """

    initial: float = 1.0
    kind: Literal["constant", "linear", "exponential"] = "linear"
    horizon: float = 100.0

    def __post_init__(self) -> None:
        if not np.isfinite(self.initial) or self.initial < 0:
            raise TaskError(f"criterion gain must be a finite number >= 0, got {self.initial}")
        if self.kind not in ("constant", "linear", "exponential"):
            raise TaskError(f"criterion schedule must be constant, linear or exponential, got {self.kind!r}")
        if not np.isfinite(self.horizon) or self.horizon <= 0:
            raise TaskError(f"criterion horizon must be > 0, got {self.horizon}")

    def __call__(self, iteration: float) -> float:
        """The gain at ``iteration`` (0-based)."""
        if self.kind == "constant":
            return self.initial
        if self.kind == "linear":
            return self.initial * max(0.0, 1.0 - iteration / self.horizon)
        return self.initial * 0.5 ** (iteration / self.horizon)


@dataclass(frozen=True, eq=False)
class Criterion:
    """An optimality criterion ``k(x)`` pulled towards ``target`` with an annealed gain.

    Unlike a constraint its error need not reach zero, so it never decides *satisfied*; it adds
    ``1/2 gain (k(x) - target)^2`` per step to the objective.
    """

    function: ArticulatoryFunction
    target: float = 0.0
    gain: GainSchedule = field(default_factory=GainSchedule)

    def cost(self, x: np.ndarray) -> float:
        """``1/2 sum_i |k(x_i) - target|^2`` over the steps ``x`` (n, dof), at unit gain."""
        values = np.stack([self.function.value(row) for row in np.atleast_2d(x)])
        return 0.5 * float(np.sum((values - self.target) ** 2))


@dataclass(frozen=True, eq=False)
class Smoothness:
    """The temporal constraint: ``I = 1/2 sum_i (d_i - d_{i-1})^T Lambda G (d_i - d_{i-1})
    + gamma sum_i |x_i - x0|^2``.

    Attributes:
        weight: ``Lambda``: a number (``weight * I``), a ``(dof,)`` diagonal or ``(dof, dof)``.
        mask: ``G``: per-unit 0/1 diagonal (don't-cares on smoothness), ``(dof,)``; all ones
            when ``None``.
        domain: ``d(x)``: ``articulatory`` (``d = x``) or ``joint`` (``d = q``, joint
            coordinates: metres and radians).
        posture: Canonical posture ``x0``, ``(dof,)``; ``None`` for no posture term.
        posture_weight: ``gamma`` >= 0.
    """

    weight: float | np.ndarray = 1.0
    mask: np.ndarray | None = None
    domain: Literal["articulatory", "joint"] = "articulatory"
    posture: np.ndarray | None = None
    posture_weight: float = 0.0

    def matrix(self, dof: int) -> np.ndarray:
        """``Lambda G`` as a ``(dof, dof)`` matrix."""
        weight = np.asarray(self.weight, dtype=float)
        if weight.ndim == 0:
            Lambda = float(weight) * np.eye(dof)
        elif weight.ndim == 1:
            Lambda = np.diag(weight)
        else:
            Lambda = weight
        G = np.ones(dof) if self.mask is None else np.asarray(self.mask, dtype=float)
        return Lambda * G  # = Lambda @ diag(G), without the cubic product (a chain of 2000 units)

    def check(self, dof: int) -> None:
        """Raise :class:`TaskError` naming the field that does not fit ``dof`` units."""
        weight = float_array(self.weight, "smoothness.weight")
        if weight.ndim == 1 and weight.shape != (dof,) or weight.ndim == 2 and weight.shape != (dof, dof):
            raise TaskError(f"smoothness.weight must be a number, {dof} entries or {dof}x{dof}")
        if weight.ndim > 2:
            raise TaskError("smoothness.weight must be a number, a vector or a matrix")
        matrix = self.matrix(dof)
        if not np.all(np.isfinite(matrix)):
            raise TaskError("smoothness.weight must be finite")
        if weight.ndim < 2:  # diagonal: its entries are its eigenvalues (no cubic eigvalsh on a long chain)
            eigenvalues, bound = np.diagonal(matrix), -0.5e-12
        else:
            symmetric = 0.5 * matrix + 0.5 * matrix.T  # halves first: no overflow
            scale = max(1.0, float(np.abs(symmetric).max()))  # eigenvalues of 1e308 entries overflow; the signs do not
            eigenvalues = np.linalg.eigvalsh(symmetric / scale)
            bound = -0.5e-12 / scale  # as eigvalsh(M + M.T) < -1e-12
        if np.any(eigenvalues < bound):
            raise TaskError("smoothness.weight must be positive semi-definite")
        if self.mask is not None:
            mask = float_array(self.mask, "smoothness.mask", (dof,))
            if not np.all((mask == 0) | (mask == 1)):
                raise TaskError("smoothness.mask entries must be 0 or 1")
        if self.domain not in ("articulatory", "joint"):
            raise TaskError(f"smoothness.domain must be articulatory or joint, got {self.domain!r}")
        if self.posture is not None:
            float_array(self.posture, "smoothness.posture", (dof,))
        if not np.isfinite(self.posture_weight) or self.posture_weight < 0:
            raise TaskError(f"smoothness.posture_weight must be >= 0, got {self.posture_weight}")
        if self.posture_weight > 0 and self.posture is None:
            raise TaskError("smoothness.posture_weight is set but smoothness.posture is missing")


@dataclass(frozen=True, eq=False)
class Sequence:
    """One sequence ``j``: its steps' configurational constraints, in order.

    Attributes:
        name: Name in tables and figures.
        steps: One constraint per time step ``i``.
        cyclic: Whether the closing step (last to first) counts in the temporal constraint.
    """

    name: str
    steps: tuple[StepConstraint, ...]
    cyclic: bool = False

    def __len__(self) -> int:
        return len(self.steps)

    def errors(self, y: np.ndarray) -> np.ndarray:
        """Each step's configurational error at achieved targets ``y`` (n, target_dim)."""
        return np.array([float(step.error(row)) for step, row in zip(self.steps, y)])

    def touch_points(self, dims: int) -> np.ndarray:
        """The 2-D positions ``(k, 2)`` the steps ask an endpoint to touch, for drawings: each
        button's, and each fully given ``eq`` pair of an endpoint's ``dims`` components."""
        points = []
        for step in self.steps:
            if isinstance(step, ButtonConstraint):
                points.append(step.button[:2])
                continue
            target = step.target
            for start in range(0, len(target) - 1, dims):
                pair = target[start : start + 2]
                if np.all(np.isfinite(pair)):
                    points.append(pair)
        return np.array(points).reshape(-1, 2)


@dataclass(frozen=True, eq=False)
class Task:
    """A task: every method reads this and nothing else.

    Attributes:
        name: Registered name or the task file's ``name``.
        plant: The plant ``y = c(x)``.
        sequences: The sequences to perform.
        tolerance: Largest configurational error (workspace units) that counts as satisfied.
        smoothness: The temporal constraint.
        gain: ``Gamma``, symmetric positive definite ``(target_dim, target_dim)``; identity if
            ``None``.
        constraints: Hard constraints on ``x`` itself, in force at every step.
        criteria: Optimality criteria on ``x``, with annealed gains.
        description: One line for ``workbench list``.
        reference_smoothness: The smoothness (articulatory units squared) of the smoothest
            satisfying trajectory known for this task from outside the study (e.g. a long
            multi-start optimisation), or ``None``; reports measure every method against the
            least of it and every satisfied row of the study.
    """

    name: str
    plant: Plant
    sequences: tuple[Sequence, ...]
    tolerance: float = DEFAULT_TOLERANCE
    smoothness: Smoothness = field(default_factory=Smoothness)
    gain: np.ndarray | None = None
    constraints: tuple[ArticulatoryConstraint, ...] = ()
    criteria: tuple[Criterion, ...] = ()
    description: str = ""
    reference_smoothness: float | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.plant, Plant):
            raise TaskError(f"plant must be a plant object, got {type(self.plant).__name__}")
        self._check_bounds()
        self._check_moves()
        if not self.sequences:
            raise TaskError("sequences is empty: a task needs at least one sequence")
        if not np.isfinite(self.tolerance) or self.tolerance <= 0:
            raise TaskError(f"tolerance must be a positive number, got {self.tolerance}")
        if self.reference_smoothness is not None and not (
            np.isfinite(self.reference_smoothness) and self.reference_smoothness >= 0
        ):
            raise TaskError(f"reference_smoothness must be a finite number >= 0, got {self.reference_smoothness}")
        k = self.plant.target_dim
        names = [s.name for s in self.sequences]
        if len(set(names)) != len(names):
            raise TaskError(f"sequence names must be unique, got {names}")
        for j, sequence in enumerate(self.sequences):
            if not sequence.steps:
                raise TaskError(f"sequences[{j}] ({sequence.name!r}) has no steps")
            for i, step in enumerate(sequence.steps):
                if step.dim != k:
                    raise TaskError(
                        f"sequences[{j}].steps[{i}] has {step.dim} components; "
                        f"plant {self.plant.name!r} has {k} target components"
                    )
                if isinstance(step, ButtonConstraint) and len(self.plant.endpoints) < 2:
                    raise TaskError(f"sequences[{j}]: assign = 'closest' needs a plant with two or more endpoints")
        self.smoothness.check(self.plant.dof)
        for n, constraint in enumerate(self.constraints):
            constraint.function.check(self.plant.dof, f"constraints[{n}]")
            self._check_user_function(constraint.function, f"constraints[{n}]")
        for n, criterion in enumerate(self.criteria):
            criterion.function.check(self.plant.dof, f"criteria[{n}]")
            self._check_user_function(criterion.function, f"criteria[{n}]")
            if criterion.function.dim != 1:
                raise TaskError(f"criteria[{n}] must be a scalar function of x")
        self._check_objective_finite()
        if self.gain is not None:
            Gamma = float_array(self.gain, "gain", (k, k))
            if not np.allclose(Gamma, Gamma.T) or np.any(np.linalg.eigvalsh(Gamma) <= 0):
                raise TaskError("gain (Gamma) must be symmetric positive definite")
            object.__setattr__(self, "gain", Gamma)

    def _check_moves(self) -> None:
        """Raise :class:`TaskError` naming the task if its plant has no unit, or none that moves
        its targets: a URDF of only fixed joints, or endpoint frames fixed to the base. "Moves" is
        a Jacobian not zero (within 1e-12 of the targets' scale) at one of
        :data:`MOVING_POSTURES` postures within the bounds."""
        plant = self.plant
        if plant.dof < 1:
            raise TaskError(
                f"task {self.name!r}: plant {plant.name!r} has no degrees of freedom (a URDF of only fixed "
                "joints?); a task needs at least one unit that moves its targets"
            )
        x = postures(plant, MOVING_POSTURES)
        with np.errstate(all="ignore"):
            scale = max(1.0, float(np.nanmax(np.abs(np.asarray(plant.fk(x), dtype=float)), initial=0.0)))
            moving = np.abs(np.asarray(plant.jacobian(x), dtype=float)) > 1e-12 * scale
        if not np.any(moving):
            raise TaskError(
                f"task {self.name!r}: no unit of plant {plant.name!r} moves its targets (their Jacobian is zero at "
                f"{MOVING_POSTURES} postures; are its endpoint frames fixed to the base?)"
            )

    def _check_bounds(self) -> None:
        """Raise :class:`TaskError` naming the first finite bound of the plant beyond
        :data:`MAX_MAGNITUDE` (an infinite one is an open side, allowed)."""
        for side in ("lower", "upper"):
            bounds = np.asarray(getattr(self.plant, side), dtype=float)
            beyond = np.flatnonzero(np.isfinite(bounds) & (np.abs(bounds) > MAX_MAGNITUDE))
            if beyond.size:
                check_magnitude(float(bounds[beyond[0]]), f"plant.{side}[{beyond[0]}]")

    def _check_user_function(self, function: ArticulatoryFunction, field: str) -> None:
        """A function of the user's (not one of the built-ins) held to its own contract:
        :func:`~workbench.model.functions.check_function` within the plant's bounds."""
        if type(function) not in BUILT_IN:
            name = f"{field} ({type(function).__name__})"
            check_function(function, self.plant.dof, self.plant.lower, self.plant.upper, name=name)

    def _check_objective_finite(self) -> None:
        """Raise :class:`TaskError` naming the weight if the temporal constraint's weights are
        so large that a trajectory within the plant's bounds can make the objective overflow.

        The bound: every step moving every unit across its whole range in the smoothness domain
        under ``|Lambda G|``, and each posture as far from ``posture`` as the bounds allow. A unit
        without bounds counts a range of 1 (no finite weight bounds its term); the criteria,
        whose gains are checked on their own, are not counted."""
        spec, plant = self.smoothness, self.plant
        steps = sum(len(s) for s in self.sequences)
        with np.errstate(over="ignore", invalid="ignore"):
            lower, upper = np.asarray(plant.lower, dtype=float), np.asarray(plant.upper, dtype=float)
            ends = (lower, upper) if spec.domain != "joint" else (plant.to_joint(lower), plant.to_joint(upper))
            span = np.abs(ends[1] - ends[0])
            span = np.where(np.isfinite(span), span, 1.0)
            moving = steps * (0.5 * span @ np.abs(spec.matrix(plant.dof)) @ span)
            resting = 0.0
            if spec.posture_weight > 0:
                far = np.maximum(np.abs(lower - spec.posture), np.abs(upper - spec.posture))
                resting = steps * spec.posture_weight * np.sum(np.where(np.isfinite(far), far, 1.0) ** 2)
            total = moving + resting
        for name, term in (
            ("smoothness.weight", moving),
            ("smoothness.posture_weight", resting),
            ("smoothness.weight", total),
        ):
            if not np.isfinite(term):
                raise TaskError(
                    f"{name} is too large: a trajectory within the plant's bounds would make the "
                    f"objective overflow to infinity; scale it down"
                )

    @property
    def Gamma(self) -> np.ndarray:
        """The gain matrix ``Gamma``, ``(target_dim, target_dim)``."""
        return np.eye(self.plant.target_dim) if self.gain is None else self.gain

    @property
    def n_steps(self) -> int:
        """Total number of steps over all sequences."""
        return sum(len(s) for s in self.sequences)
