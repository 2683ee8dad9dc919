"""The plant y = c(x): a Pinocchio model seen through an articulation and its endpoint frames."""

from __future__ import annotations

from collections.abc import Sequence
from functools import cached_property, partial
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from robots import _checks as checks
from robots import urdf
from robots.articulation import Articulation
from robots.compiled import Kinematics, kinematics
from robots.errors import RobotError
from robots.kinematics import (
    CasadiOps,
    TorchOps,
    chain,
    check_joint_count,
    check_joints,
    compile_model,
    evaluate,
    joint_kinematics,
    planar,
    planar_kinematics,
    poses,
)
from robots.plant import Capabilities

if TYPE_CHECKING:
    import casadi
    import torch


AXES = "xyz"
"""The world axes a target component can measure."""

FRAME_AXES = "XYZ"
"""A frame's own axes, whose world components a target component can measure."""

COMPONENTS = (*AXES, *(f"{a}{w}" for a in FRAME_AXES for w in AXES))
"""The components of an endpoint frame a target can measure: ``x``, ``y``, ``z``, its origin in
the world (workspace units); ``Xx`` .. ``Zz``, the world ``x``, ``y`` or ``z`` component of its
own ``X``, ``Y`` or ``Z`` axis (a unit vector: ``Zz = -1`` is a tool pointing straight down)."""

PINOCCHIO_JOINTS = 64
"""The most joint coordinates for which a robot's NumPy kinematics come from Pinocchio. Above it
Pinocchio's ``Data`` is too large to hold (it allocates four nv x nv x nv tensors of second-order
dynamics derivatives, 32 nv^3 bytes: 8.4 MB at 64, 32 GB at 1000), so values and Jacobians come
from the compiled model (:func:`robots.kinematics.joint_kinematics`, linear in the joints) and the
robot declares no Pinocchio model to the peer methods, which would build a ``Data`` of their own."""


def component_codes(coords: str | Sequence[str]) -> tuple[int, ...]:
    """The components ``coords`` as :class:`~robots.kinematics.Program` codes: ``"xyz"`` (letters
    of :data:`AXES`, the origin), or names of :data:`COMPONENTS` as a sequence or a string
    separated by spaces or commas (``"x y z Zz"``); RobotError unless they are distinct and known."""
    if isinstance(coords, str):
        names = tuple(coords) if coords and set(coords) <= set(AXES) else tuple(coords.replace(",", " ").split())
    else:
        names = tuple(coords) if all(isinstance(c, str) for c in coords) else ()
    if not names or len(set(names)) != len(names) or not set(names) <= set(COMPONENTS):
        raise RobotError(
            f"coords must be distinct components of x, y, z (the frame's origin) and Xx .. Zz (the world "
            f"x, y or z of the frame's X, Y or Z axis), e.g. 'xyz' or 'x y z Zz'; got {coords!r}."
        )
    return tuple(AXES.index(c) if c in AXES else 3 + 3 * FRAME_AXES.index(c[0]) + AXES.index(c[1]) for c in names)


class Robot:
    """A plant y = c(x) from articulatory units x to what its endpoint frames measure, y.

    x (dof,) are the paper's articulatory units, each in [-1, 1]; the articulation maps them to the
    model's joint coordinates q (workspace units for prismatic joints, radians for revolute ones);
    y (target_dim,) stacks, frame by frame, the ``components`` of each endpoint frame
    (:data:`COMPONENTS`): its origin's world coordinates (workspace units) and the world components
    of its own axes (unit vectors).

    NumPy values and Jacobians come straight from Pinocchio (from the compiled model above
    :data:`PINOCCHIO_JOINTS` joints, where Pinocchio's work buffers grow as their cube, and for
    :meth:`link_points`); :meth:`casadi_fk` and :meth:`torch_fk` are generated from the same model
    by :mod:`robots.kinematics`. The robot keeps its own copy of the model, whose position limits
    it sets to the joint interval the articulation maps [-1, 1] onto; treat ``model`` as
    read-only. One Robot holds one ``pin.Data`` scratch buffer (made at its first use), so do not
    share an instance between threads.

    Attributes:
        name: The robot's name.
        model: The Pinocchio model.
        frames: Names of the endpoint frames, in target order.
        components: The components measured per frame, e.g. ("x", "y") for the planar arms
            (``coords`` writes them as one string, "xy" or "x y z Zz").
        articulation: The map x -> q.
    """

    def __init__(
        self,
        model: pin.Model,
        frames: str | Sequence[str],
        coords: str,
        articulation: Articulation,
        name: str | None = None,
    ) -> None:
        """Wrap a copy of ``model``; RobotError if a frame, coords, joint or articulation is bad, or
        if the model has more joints than :data:`robots.kinematics.MAX_JOINTS`."""
        check_joint_count(model.njoints - 1, f"the model {model.name!r}")
        check_joints(model)
        if articulation.dof != model.nq:
            raise RobotError(
                f"the articulation has {articulation.dof} units but the model has {model.nq} joint coordinates."
            )
        codes = component_codes(coords)
        frames = (frames,) if isinstance(frames, str) else tuple(frames)
        if not frames or len(set(frames)) != len(frames):
            raise RobotError(f"frames must be one or more distinct frame names; got {frames}.")
        for frame in frames:
            if not model.existFrame(frame):
                known = ", ".join(dict.fromkeys(f.name for f in model.frames))
                raise RobotError(f"the model has no frame {frame!r}; its frames are: {known}.")
        self.name: str = name or model.name
        self.model: pin.Model = pin.Model(model)
        self.frames: tuple[str, ...] = frames
        self.components: tuple[str, ...] = tuple(COMPONENTS[code] for code in codes)
        """The components measured per frame (:data:`COMPONENTS`), in target order."""
        self.articulation: Articulation = articulation
        self.model.lowerPositionLimit, self.model.upperPositionLimit = articulation.joint_limits(self.lower, self.upper)
        self._frame_ids = tuple(self.model.getFrameId(frame) for frame in frames)
        self._axes = list(codes)
        self._rows = [slice(rows[0], rows[-1] + 1) for rows in self.endpoints]
        contiguous = self._axes == list(range(self._axes[0], self._axes[0] + len(self._axes)))
        self._axes_index = slice(self._axes[0], self._axes[-1] + 1) if contiguous else self._axes
        self._program = compile_model(self.model, self._frame_ids, self._axes)
        self.uses_pinocchio: bool = self.model.nq <= PINOCCHIO_JOINTS
        """Whether :meth:`fk` and :meth:`jacobian` come from Pinocchio (at most
        :data:`PINOCCHIO_JOINTS` joint coordinates), not from the compiled model."""

        self._planar = planar(self._program)
        self._compiled: Kinematics | None = None if self._planar is None else kinematics(self._planar, articulation)
        self._casadi_fk: casadi.Function | None = None
        self._casadi_joint_fk: casadi.Function | None = None

    @cached_property
    def _data(self) -> pin.Data:
        """Pinocchio's work buffers, made at the first Pinocchio call (never above
        :data:`PINOCCHIO_JOINTS`, where their size grows as the cube of the joints)."""
        return self.model.createData()

    @property
    def coords(self) -> str:
        """:attr:`components` as ``coords`` is written: ``"xyz"`` for origin coordinates only,
        else the names separated by spaces (``"x y z Zz"``)."""
        return "".join(self.components) if set(self.components) <= set(AXES) else " ".join(self.components)

    def __repr__(self) -> str:
        return f"Robot({self.name!r}, dof={self.dof}, frames={self.frames}, coords={self.coords!r})"

    @cached_property
    def capabilities(self) -> Capabilities:
        """What the robot offers beyond the plant protocol (:class:`robots.plant.Capabilities`):
        :meth:`batch_fk`, :meth:`fk_jacobian` unchecked, :attr:`articulation` with
        :meth:`casadi_joint_fk`, :meth:`link_points` (when the targets are origin coordinates only:
        a polyline ends at its target, which a frame axis is not), itself as the Pinocchio plant
        (where :attr:`uses_pinocchio`), and, for a planar model measuring origins only (every
        rotation about z, as the paper's arms), the compiled closed form of :mod:`robots.compiled`.

        Pinocchio is the general path of every kinematics here; the closed forms of a planar
        model are its fast paths, chosen here and in :meth:`batch_fk` alone, and held to it by
        ``tests/test_fast_paths.py`` (to 1e-12; the compiled Jacobian at the bounds to 1e-9).
        """
        return Capabilities(
            batch_fk=self.batch_fk,
            fk_jacobian=partial(self.fk_jacobian, check=False),
            compiled=self._compiled,
            articulation=self.articulation,
            casadi_joint_fk=self.casadi_joint_fk,
            link_points=self.link_points if self._program.positions_only else None,
            pinocchio=self if self.uses_pinocchio else None,
        )

    # ------------------------------------------------------------------------------- dimensions

    @property
    def dof(self) -> int:
        """Number of articulatory units (= joint coordinates, model.nq)."""
        return self.model.nq

    @property
    def target_dim(self) -> int:
        """Dimension of target space, len(frames) * len(components)."""
        return len(self.frames) * len(self.components)

    @property
    def endpoints(self) -> tuple[tuple[int, ...], ...]:
        """Per endpoint frame, the indices of its components in y, e.g. ((0, 1), (2, 3))."""
        n = len(self.components)
        return tuple(tuple(range(k * n, (k + 1) * n)) for k in range(len(self.frames)))

    @cached_property
    def lower(self) -> np.ndarray:
        """Lower articulatory bounds (dof,): -1, the paper's output-unit range (read-only: one
        array for every caller, which solvers read at every call)."""
        return _read_only(np.full(self.dof, -1.0))

    @cached_property
    def upper(self) -> np.ndarray:
        """Upper articulatory bounds (dof,): +1 (read-only)."""
        return _read_only(np.full(self.dof, 1.0))

    # -------------------------------------------------------------------------- NumPy (Pinocchio)

    def fk(self, x: np.ndarray) -> np.ndarray:
        """Target vector y = c(x): (dof,) -> (target_dim,), or (N, dof) -> (N, target_dim)."""
        return self._joint_fk(self.to_joint(x))

    def joint_fk(self, q: np.ndarray) -> np.ndarray:
        """Target vector as a function of joint coordinates q, shaped like :meth:`fk`."""
        return self._joint_fk(checks.configuration(q, self.dof, "q"))

    def jacobian(self, x: np.ndarray) -> np.ndarray:
        """dy/dx: (dof,) -> (target_dim, dof), or (N, dof) -> (N, target_dim, dof).

        Pinocchio's frame Jacobian (LOCAL_WORLD_ALIGNED, translational rows ``coords``; above
        :data:`PINOCCHIO_JOINTS` the compiled model's) times the articulation's diagonal dq/dx, the
        chain rule through asin.
        """
        x = checks.configuration(x, self.dof, "x")
        q = np.atleast_2d(self.to_joint(x))
        dq_dx = np.atleast_2d(self.articulation.dq_dx(x))
        jacobians = np.empty((len(q), self.target_dim, self.dof))
        for n, (qn, dn) in enumerate(zip(q, dq_dx)):
            jacobians[n] = self._kinematics(qn, dn)[1]
        return jacobians if x.ndim == 2 else jacobians[0]

    def fk_jacobian(self, x: np.ndarray, check: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """``y = c(x)`` (target_dim,) and ``dy/dx`` (target_dim, dof) at one posture x (dof,),
        from one Pinocchio pass per endpoint frame (one pass of the compiled model above
        :data:`PINOCCHIO_JOINTS`): equal bit for bit to :meth:`fk` and
        :meth:`jacobian`, at about the cost of the Jacobian alone.

        ``check=False`` skips the input checks, for a solver's iterates (float arrays (dof,)
        kept within the bounds): x is then trusted.
        """
        if check:
            x = checks.configuration(x, self.dof, "x")
            if x.ndim != 1:
                raise RobotError(f"fk_jacobian takes one posture, shape ({self.dof},); got {x.shape}.")
        return self._kinematics(self.articulation.to_joint(x, check), self.articulation.dq_dx(x, check))

    def batch_fk(self, x: np.ndarray) -> np.ndarray:
        """:meth:`fk` vectorised over a batch, for the learner (the capability ``batch_fk``):
        (N, dof) -> (N, target_dim), or (dof,) -> (target_dim,).

        For a planar model (every rotation about z, as the paper's arms) it evaluates the compiled
        model in closed form with elementwise NumPy operations (:func:`robots.kinematics.planar`),
        about a hundred times faster than :meth:`fk`'s loop over Pinocchio at 1000 rows, equal to
        it to 1e-15, and each row independent of the batch it is in; otherwise it is :meth:`fk`.
        """
        if self._planar is None:
            return self.fk(x)
        q = self.to_joint(x)
        return planar_kinematics(self._planar, np.atleast_2d(q)).reshape(q.shape[:-1] + (-1,))

    def to_joint(self, x: np.ndarray) -> np.ndarray:
        """Joint coordinates q of articulatory units x (see :meth:`Articulation.to_joint`)."""
        return self.articulation.to_joint(x)

    def to_articulatory(self, q: np.ndarray) -> np.ndarray:
        """Articulatory units x of joint coordinates q (:meth:`Articulation.to_articulatory`)."""
        return self.articulation.to_articulatory(q)

    def link_points(self, x: np.ndarray) -> list[np.ndarray]:
        """For drawing posture x (dof,): per endpoint frame, the polyline (k, d) in the measured
        origin axes (x and y when none is measured).

        The polyline is the arm as the paper draws it: it starts at its base, goes through the
        origin of each revolute joint and of each joint after the first revolute one, and ends at
        the frame, with consecutive duplicate points removed. The base is the world origin (the
        robot's root, where a fixed-base arm such as the Panda stands, its first link drawn up to
        the shoulder) unless prismatic joints before the first revolute one move the arm (the
        paper's arms translate theirs): then it is that joint's origin, wherever they have moved
        it.
        """
        x = checks.configuration(x, self.dof, "x")
        if x.ndim != 1:
            raise RobotError(f"link_points draws one posture, shape ({self.dof},); got {x.shape}.")
        program = self._program
        world = poses(program, self.to_joint(x))
        polylines = []
        for endpoint in program.endpoints:
            steps = chain(program, endpoint.parent)
            revolute = [k for k, j in enumerate(steps) if program.joints[j].motion == "revolute"]
            carried = revolute[0] if revolute else 0  # the prismatic joints before the first revolute one
            base = [] if carried else [np.zeros(3)]  # they carry the base; else the robot's root
            points = [*base, *(world[j][1] for j in steps[carried:])]
            rotation, position = world[endpoint.parent] if endpoint.parent >= 0 else (np.eye(3), np.zeros(3))
            points.append(position + rotation @ endpoint.translation)
            points = np.array(points)[:, [code for code in self._axes if code < 3] or [0, 1]]
            keep = np.r_[True, np.linalg.norm(np.diff(points, axis=0), axis=1) > 1e-12]
            polylines.append(points[keep])
        return polylines

    # ------------------------------------------------------------------------ generated backends

    def casadi_fk(self) -> casadi.Function:
        """CasADi function "fk": x (dof, 1) -> y (target_dim, 1), built once per robot in SX."""
        if self._casadi_fk is None:
            import casadi

            x = casadi.SX.sym("x", self.dof)
            y = evaluate(self._program, self.articulation.casadi_to_joint(x), CasadiOps())
            self._casadi_fk = casadi.Function("fk", [x], [casadi.SX(y)], ["x"], ["y"])
        return self._casadi_fk

    def casadi_joint_fk(self) -> casadi.Function:
        """CasADi function "joint_fk": q (dof, 1) -> y (target_dim, 1), joint coordinates in, SX,
        built once per robot from the same compiled model as :meth:`casadi_fk`."""
        if self._casadi_joint_fk is None:
            import casadi

            q = casadi.SX.sym("q", self.dof)
            y = evaluate(self._program, q, CasadiOps())
            self._casadi_joint_fk = casadi.Function("joint_fk", [q], [casadi.SX(y)], ["q"], ["y"])
        return self._casadi_joint_fk

    def torch_fk(self, x: torch.Tensor) -> torch.Tensor:
        """Differentiable y = c(x) for a float tensor x (..., dof) -> (..., target_dim), same dtype.

        asin units give NaN outside [-1, 1]; keep x inside (e.g. x = tanh(activation)).
        """
        import torch

        if not isinstance(x, torch.Tensor) or not x.is_floating_point():
            kind = type(x).__name__
            raise RobotError(f"torch_fk takes a floating-point torch.Tensor; got a {kind}.")
        if x.ndim == 0 or x.shape[-1] != self.dof:
            raise RobotError(f"x must have shape (..., {self.dof}); got {tuple(x.shape)}.")
        return evaluate(self._program, self.articulation.torch_to_joint(x), TorchOps(x))

    # -------------------------------------------------------------------------------- export

    def to_urdf(self, path: str | Path) -> Path:
        """Write the model as URDF to ``path`` (see :func:`robots.urdf.write_urdf`); returns it."""
        return urdf.write_urdf(path, self.model, self.frames, self.name)

    # -------------------------------------------------------------------------------- private

    def _joint_fk(self, q: np.ndarray) -> np.ndarray:
        """``y`` of each row of ``q``, each distinct posture of a batch evaluated once (a history's
        records repeat the postures of steps that stopped: the pseudoinverse's on a 256-step circle
        and its answer hold 510 distinct postures in 768 rows). Each row's ``y`` is its own
        evaluation's, to the bit, whatever it is batched with."""
        batch = np.atleast_2d(q)
        distinct, where = _distinct_rows(batch) if len(batch) > DISTINCT_FROM else (batch, None)
        y = np.empty((len(distinct), self.target_dim))
        for n, qn in enumerate(distinct):
            y[n] = self._kinematics(qn)[0]
        if where is not None:
            y = y[where]
        return y if q.ndim == 2 else y[0]

    def _kinematics(self, q: np.ndarray, dq_dx: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray | None]:
        """``y`` (target_dim,) at joint coordinates q (dof,) and, given the diagonal ``dq_dx``,
        ``dy/dx`` (target_dim, dof): from Pinocchio, whose ``computeFrameJacobian`` computes the
        joint placements as ``forwardKinematics`` does, to the same bits; above
        :data:`PINOCCHIO_JOINTS`, from :func:`robots.kinematics.joint_kinematics`, whose ``y`` is
        the same with or without the Jacobian."""
        if not self.uses_pinocchio:
            y, dy_dq = joint_kinematics(self._program, q, self.dof)
            return y, None if dq_dx is None else dy_dq * dq_dx
        y = np.empty(self.target_dim)
        if dq_dx is None:
            pin.forwardKinematics(self.model, self._data, q)
            for fid, rows in zip(self._frame_ids, self._rows):
                y[rows] = self._measured(pin.updateFramePlacement(self.model, self._data, fid))
            return y, None
        J = np.empty((self.target_dim, self.dof))
        for fid, rows in zip(self._frame_ids, self._rows):
            # (6, nv); Pinocchio returns a one-joint model's as a vector (6,)
            frame_jacobian = pin.computeFrameJacobian(self.model, self._data, q, fid, pin.LOCAL_WORLD_ALIGNED)
            frame_jacobian = frame_jacobian.reshape(6, -1)
            placement = pin.updateFramePlacement(self.model, self._data, fid)
            J[rows] = self._measured_jacobian(frame_jacobian, placement.rotation) * dq_dx
            y[rows] = self._measured(placement)
        return y, J

    def _measured(self, placement: pin.SE3) -> np.ndarray:
        """The measured components of a frame at ``placement`` (its world pose): origin
        coordinates, and for a frame axis ``a`` the world components of the rotation's column ``a``."""
        if self._program.positions_only:
            return placement.translation[self._axes_index]
        return np.concatenate([placement.translation, placement.rotation.T.ravel()])[self._axes]

    def _measured_jacobian(self, frame_jacobian: np.ndarray, rotation: np.ndarray) -> np.ndarray:
        """d(components)/dq from the frame's Jacobian (6, nv) in LOCAL_WORLD_ALIGNED (linear rows,
        then angular ``omega``) and its world ``rotation``: an axis ``a = R e_k`` moves as
        ``da/dq_j = omega_j x a``."""
        if self._program.positions_only:
            return frame_jacobian[self._axes_index]
        angular = frame_jacobian[3:]
        axes = [np.cross(angular.T, rotation[:, k]).T for k in range(3)]  # (3, nv) each
        return np.vstack([frame_jacobian[:3], *axes])[self._axes]


DISTINCT_FROM = 8
"""Batches of more rows than this are evaluated posture by distinct posture (:meth:`Robot._joint_fk`);
for fewer, finding the distinct ones costs more than a repeated evaluation saves."""


def _distinct_rows(rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The distinct rows of ``rows`` (N, n), equal bit for bit, and where each row is among them:
    ``distinct[where] == rows``."""
    rows = np.ascontiguousarray(rows)
    keys = rows.view(np.dtype((np.void, rows.dtype.itemsize * rows.shape[1]))).ravel()
    _, first, where = np.unique(keys, return_index=True, return_inverse=True)
    return rows[first], where.ravel()


def _read_only(array: np.ndarray) -> np.ndarray:
    """``array``, no longer writeable."""
    array.flags.writeable = False
    return array
