"""Forward kinematics compiled from a Pinocchio model, evaluated by CasADi or Torch.

:func:`compile_model` walks the model once (``model.parents``, ``model.jointPlacements``, each
joint's type and axis, the endpoint frames' placements) and produces a :class:`Program`: the joint
steps in topological order plus one endpoint per frame. :func:`evaluate` interprets a program with
an *ops* object that supplies the handful of array primitives it needs; :class:`CasadiOps` and
:class:`TorchOps` are the two backends. Geometry is never re-typed by hand, so a backend can only
disagree with Pinocchio through a bug in this file, which the tests would catch.

Poses follow Pinocchio's convention: joint i's world pose is
``oMi[i] = oMi[parent] * jointPlacements[i] * J_i(q_i)`` with J_i a rotation about, or a
translation along, the joint's unit axis; a frame's origin is ``oMi[parentJoint] * placement``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import Any, Literal, Protocol

import numpy as np
import pinocchio as pin

from robots.errors import RobotError

Motion = Literal["revolute", "prismatic"]

AXIS_TOLERANCE = 1e-9
"""How far from 1 an unaligned joint's axis norm may be (Pinocchio does not normalise it)."""

MAX_JOINTS = 2000
"""The most joints a plant may have; a larger model or URDF is refused in one line
(:func:`check_joint_count`). Building a robot grows linearly with its joints up to it
(benchmarks/README.md, "Issue 32: plants of many joints": a chain of 1999 links is read and
built in 0.4 s, and a pseudoinverse solve on it stays within 0.43 GB of RSS). The bound is set
by Pinocchio's URDF parser, which recurses once per link and overflows an 8 MB stack (a
segmentation fault, no message) on a chain of between 3750 and 4000 links: the limit keeps half
of that in reserve."""

_UNIT_AXES = {"X": (1.0, 0.0, 0.0), "Y": (0.0, 1.0, 0.0), "Z": (0.0, 0.0, 1.0)}


@dataclass(frozen=True, eq=False)
class JointStep:
    """One joint: constant placement in its parent's frame, then its motion.

    Attributes:
        parent: Index of the parent step in :attr:`Program.joints`, or -1 for the world.
        rotation: Placement rotation (3, 3) in the parent joint's frame.
        translation: Placement translation (3,) in the parent joint's frame, workspace units.
        motion: "revolute" (q in radians) or "prismatic" (q in workspace units).
        axis: Unit axis (3,) of the motion in the joint's own frame.
        q_index: Index of the joint's coordinate in q.
    """

    parent: int
    rotation: np.ndarray
    translation: np.ndarray
    motion: Motion
    axis: np.ndarray
    q_index: int


@dataclass(frozen=True, eq=False)
class Endpoint:
    """An endpoint frame: its origin ``translation`` (3,) (workspace units) and its axes
    ``rotation`` (3, 3) in the frame of step ``parent`` (-1 for the world)."""

    parent: int
    translation: np.ndarray
    rotation: np.ndarray


@dataclass(frozen=True, eq=False)
class Program:
    """Forward kinematics y = stack over endpoints of the components ``coords`` of each frame, as
    data: code ``w`` in 0..2 is the world component ``w`` of the frame's origin, code
    ``3 + 3 a + w`` the world component ``w`` of the frame's axis ``a`` (0: X, 1: Y, 2: Z), the
    column ``a`` of its rotation (:func:`robots.robot.component_codes`)."""

    joints: tuple[JointStep, ...]
    endpoints: tuple[Endpoint, ...]
    coords: tuple[int, ...]

    @cached_property
    def positions_only(self) -> bool:
        """Whether every component is an origin coordinate (no frame axis): read at every posture
        the plant evaluates, so found once."""
        return all(code < 3 for code in self.coords)


def joint_motion(model: pin.Model, joint_id: int) -> tuple[Motion, np.ndarray]:
    """The motion kind and unit axis of joint ``joint_id``; RobotError if it is not supported.

    Supported are Pinocchio's one-coordinate revolute and prismatic joints, axis-aligned
    (JointModelRX/RY/RZ, PX/PY/PZ) or not (RevoluteUnaligned, PrismaticUnaligned). A continuous
    joint (RUBX/RUBY/RUBZ, RevoluteUnboundedUnaligned: two coordinates, cos and sin, for one unit)
    is refused with the advice to give it limits.
    """
    joint = model.joints[joint_id]
    kind = joint.shortname().removeprefix("JointModel")
    name = model.names[joint_id]
    if kind in {"RevoluteUnaligned", "PrismaticUnaligned"}:
        axis = np.array(joint.extract().axis, dtype=float)
        norm = np.linalg.norm(axis)
        if abs(norm - 1.0) > AXIS_TOLERANCE:
            raise RobotError(f"joint {name!r} has an axis of norm {norm:.6g}, not 1.")
        return ("revolute" if kind.startswith("Revolute") else "prismatic"), axis
    if len(kind) == 2 and kind[0] in "RP" and kind[1] in _UNIT_AXES:
        return ("revolute" if kind[0] == "R" else "prismatic"), np.array(_UNIT_AXES[kind[1]])
    if kind.startswith(("RUB", "RevoluteUnbounded")):
        raise RobotError(
            f"joint {name!r} is continuous (unbounded), which Pinocchio gives two coordinates (cos, sin) where "
            'a unit needs one; make it revolute with limits, e.g. lower="-3.141592653589793" upper="3.141592653589793".'
        )
    raise RobotError(
        f"joint {name!r} has type {joint.shortname()}; only revolute and prismatic joints with "
        "one coordinate are supported."
    )


def check_joint_count(count: int, what: str) -> None:
    """RobotError naming ``what`` (e.g. "the URDF arm.urdf") if its ``count`` joints exceed
    :data:`MAX_JOINTS`."""
    if count > MAX_JOINTS:
        raise RobotError(f"{what} has {count} joints; a plant may have at most {MAX_JOINTS}.")


def check_joints(model: pin.Model) -> None:
    """RobotError unless every joint of ``model`` is supported (see :func:`joint_motion`)."""
    for joint_id in range(1, model.njoints):
        joint_motion(model, joint_id)


def compile_model(model: pin.Model, frame_ids: Sequence[int], coords: Sequence[int]) -> Program:
    """Compile the kinematics of ``model`` from the world to the frames ``frame_ids``.

    Only the joints on the paths from the world to the frames become steps, so a large tree costs
    only its relevant branches. ``coords`` are the components (0: x, 1: y, 2: z) kept per frame.
    """
    frames = [model.frames[fid] for fid in frame_ids]
    needed: set[int] = set()
    for frame in frames:
        joint_id = frame.parentJoint
        while joint_id != 0:
            needed.add(joint_id)
            joint_id = model.parents[joint_id]
    step_of = {0: -1}
    joints = []
    for joint_id in sorted(needed):  # Pinocchio numbers every parent before its children.
        motion, axis = joint_motion(model, joint_id)
        placement = model.jointPlacements[joint_id]
        joints.append(
            JointStep(
                parent=step_of[model.parents[joint_id]],
                rotation=np.array(placement.rotation),
                translation=np.array(placement.translation),
                motion=motion,
                axis=axis,
                q_index=model.joints[joint_id].idx_q,
            )
        )
        step_of[joint_id] = len(joints) - 1
    endpoints = tuple(
        Endpoint(step_of[frame.parentJoint], np.array(frame.placement.translation), np.array(frame.placement.rotation))
        for frame in frames
    )
    return Program(tuple(joints), endpoints, tuple(coords))


class Ops(Protocol):
    """The array primitives :func:`evaluate` needs, on the backend's own array type."""

    def constant(self, value: np.ndarray) -> Any:
        """A constant matrix (3, 3) or vector (3,)."""

    def coordinate(self, q: Any, index: int) -> Any:
        """Scalar q[index] (batched over leading dimensions where the backend has them)."""

    def cos(self, s: Any) -> Any: ...

    def sin(self, s: Any) -> Any: ...

    def times(self, s: Any, value: np.ndarray) -> Any:
        """Scalar s times the constant matrix or vector ``value``."""

    def compose(self, a: Any, b: Any) -> Any:
        """Matrix product a b of two rotations (3, 3)."""

    def apply(self, rotation: Any, v: Any) -> Any:
        """Rotation (3, 3) applied to the vector (3,) v."""

    def select(self, v: Any, indices: tuple[int, ...]) -> Any:
        """The components ``indices`` of the vector v."""

    def column(self, rotation: Any, index: int) -> Any:
        """Column ``index`` (3,) of the rotation (3, 3): one of the frame's axes in the world."""

    def concat(self, parts: list[Any]) -> Any:
        """The vectors ``parts`` stacked end to end."""


def evaluate(program: Program, q: Any, ops: Ops) -> Any:
    """Interpret ``program`` at joint coordinates ``q`` with the primitives ``ops``.

    A revolute joint rotates by R(q) = I + sin(q) K + (1 - cos(q)) K^2 (Rodrigues, K the cross-
    product matrix of its unit axis); a prismatic joint translates by q * axis.
    """
    world = (ops.constant(np.eye(3)), ops.constant(np.zeros(3)))
    poses = []
    for step in program.joints:
        rotation, position = poses[step.parent] if step.parent >= 0 else world
        position = position + ops.apply(rotation, ops.constant(step.translation))
        rotation = ops.compose(rotation, ops.constant(step.rotation))
        qi = ops.coordinate(q, step.q_index)
        if step.motion == "revolute":
            k = _cross_matrix(step.axis)
            turn = ops.constant(np.eye(3)) + ops.times(ops.sin(qi), k)
            rotation = ops.compose(rotation, turn + ops.times(1 - ops.cos(qi), k @ k))
        else:
            position = position + ops.apply(rotation, ops.times(qi, step.axis))
        poses.append((rotation, position))
    outputs = []
    for endpoint in program.endpoints:
        rotation, position = poses[endpoint.parent] if endpoint.parent >= 0 else world
        origin = position + ops.apply(rotation, ops.constant(endpoint.translation))
        if program.positions_only:
            outputs.append(ops.select(origin, program.coords))
            continue
        frame = ops.compose(rotation, ops.constant(endpoint.rotation))
        for code in program.coords:
            if code < 3:
                outputs.append(ops.select(origin, (code,)))
            else:
                axis, component = divmod(code - 3, 3)
                outputs.append(ops.select(ops.column(frame, axis), (component,)))
    return ops.concat(outputs)


def poses(program: Program, q: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
    """Per joint step of ``program``, its world pose after its motion at joint coordinates ``q``
    (nq,): the rotation (3, 3) and origin (3,), Pinocchio's ``oMi`` of that joint (see
    :func:`evaluate`), in one pass over the steps: time and memory linear in their number."""
    identity, zero = np.eye(3), np.zeros(3)
    out: list[tuple[np.ndarray, np.ndarray]] = []
    for step in program.joints:
        rotation, position = out[step.parent] if step.parent >= 0 else (identity, zero)
        position = position + rotation @ step.translation
        rotation = rotation @ step.rotation
        qi = q[step.q_index]
        if step.motion == "revolute":
            k = _cross_matrix(step.axis)
            rotation = rotation @ (identity + np.sin(qi) * k + (1.0 - np.cos(qi)) * (k @ k))
        else:
            position = position + rotation @ (qi * step.axis)
        out.append((rotation, position))
    return out


def chain(program: Program, step: int) -> list[int]:
    """The joint steps from the world to ``step`` (-1: none), root first."""
    steps = []
    while step >= 0:
        steps.append(step)
        step = program.joints[step].parent
    return steps[::-1]


def joint_kinematics(program: Program, q: np.ndarray, nq: int) -> tuple[np.ndarray, np.ndarray]:
    """``y`` (K,) and ``dy/dq`` (K, nq) at one posture ``q`` (nq,), from :func:`poses`: the
    plant's NumPy kinematics where Pinocchio's ``Data`` would be too large
    (:data:`robots.robot.PINOCCHIO_JOINTS`). Time and memory grow linearly with the joints.

    A revolute joint of world axis ``w`` at ``p`` moves an origin ``o`` as ``w x (o - p)`` and a
    frame axis ``a`` as ``w x a``; a prismatic joint of world axis ``w`` moves an origin as ``w``
    and no axis: the columns of Pinocchio's LOCAL_WORLD_ALIGNED frame Jacobian.
    """
    world = poses(program, q)
    values = np.empty(len(program.endpoints) * len(program.coords))
    jacobian, row = np.zeros((len(values), nq)), 0
    for endpoint in program.endpoints:
        rotation, position = world[endpoint.parent] if endpoint.parent >= 0 else (np.eye(3), np.zeros(3))
        origin = position + rotation @ endpoint.translation
        frame = rotation @ endpoint.rotation
        steps = chain(program, endpoint.parent)
        columns = [program.joints[j].q_index for j in steps]
        axes = np.array([world[j][0] @ program.joints[j].axis for j in steps]).reshape(-1, 3)
        revolute = np.array([program.joints[j].motion == "revolute" for j in steps], dtype=bool)
        at = np.array([world[j][1] for j in steps]).reshape(-1, 3)
        moves_origin = np.where(revolute[:, None], np.cross(axes, origin - at), axes)  # (m, 3)
        for code in program.coords:
            if code < 3:
                values[row], jacobian[row, columns] = origin[code], moves_origin[:, code]
            else:
                axis, component = divmod(code - 3, 3)
                turns = np.where(revolute[:, None], np.cross(axes, frame[:, axis]), 0.0)
                values[row], jacobian[row, columns] = frame[component, axis], turns[:, component]
            row += 1
    return values, jacobian


def _cross_matrix(axis: np.ndarray) -> np.ndarray:
    """K with K v = axis x v."""
    ax, ay, az = axis
    return np.array([[0.0, -az, ay], [az, 0.0, -ax], [-ay, ax, 0.0]])


class CasadiOps:
    """:class:`Ops` on CasADi column vectors and 3x3 matrices (SX or MX)."""

    def __init__(self) -> None:
        import casadi

        self._ca = casadi

    def constant(self, value: np.ndarray) -> Any:
        return self._ca.DM(value)

    def coordinate(self, q: Any, index: int) -> Any:
        return q[index]

    def cos(self, s: Any) -> Any:
        return self._ca.cos(s)

    def sin(self, s: Any) -> Any:
        return self._ca.sin(s)

    def times(self, s: Any, value: np.ndarray) -> Any:
        return s * self._ca.DM(value)

    def compose(self, a: Any, b: Any) -> Any:
        return self._ca.mtimes(a, b)

    def apply(self, rotation: Any, v: Any) -> Any:
        return self._ca.mtimes(rotation, v)

    def select(self, v: Any, indices: tuple[int, ...]) -> Any:
        return v[list(indices)]

    def column(self, rotation: Any, index: int) -> Any:
        return rotation[:, index]

    def concat(self, parts: list[Any]) -> Any:
        return self._ca.vertcat(*parts)


class TorchOps:
    """:class:`Ops` on Torch tensors batched over leading dimensions: vectors (..., 3), rotations
    (..., 3, 3), scalars (...); constants take the dtype and device of ``like``."""

    def __init__(self, like: Any) -> None:
        import torch

        self._torch = torch
        self._dtype = like.dtype
        self._device = like.device

    def constant(self, value: np.ndarray) -> Any:
        return self._torch.as_tensor(value, dtype=self._dtype, device=self._device)

    def coordinate(self, q: Any, index: int) -> Any:
        return q[..., index]

    def cos(self, s: Any) -> Any:
        return self._torch.cos(s)

    def sin(self, s: Any) -> Any:
        return self._torch.sin(s)

    def times(self, s: Any, value: np.ndarray) -> Any:
        return s.reshape(s.shape + (1,) * value.ndim) * self.constant(value)

    def compose(self, a: Any, b: Any) -> Any:
        return self._torch.matmul(a, b)

    def apply(self, rotation: Any, v: Any) -> Any:
        return self._torch.matmul(rotation, v.unsqueeze(-1)).squeeze(-1)

    def select(self, v: Any, indices: tuple[int, ...]) -> Any:
        return v[..., list(indices)]

    def column(self, rotation: Any, index: int) -> Any:
        return rotation[..., :, index]

    def concat(self, parts: list[Any]) -> Any:
        # An endpoint fixed to the world is a constant (3,); broadcast it to the batch.
        return self._torch.cat(self._torch.broadcast_tensors(*parts), dim=-1)


@dataclass(frozen=True, eq=False)
class Planar:
    """A :class:`Program` whose rotations are all about the world z axis, in closed form.

    Every placement rotation is a turn by ``turn[k]`` about z and every revolute joint turns about
    ``axis_sign[k] * z``, so a pose is an angle ``phi`` and a position, and a joint's world frame
    is ``phi_parent + turn + sign q`` at ``p_parent + R(phi_parent) t``. :func:`planar_kinematics`
    evaluates that with elementwise NumPy operations over a batch, so each row's value does not
    depend on the batch it is in.

    Attributes:
        program: The compiled program.
        turn: Per joint step, its placement's rotation angle about z, radians.
        axis_sign: Per joint step, +1 or -1: a revolute joint's axis is ``axis_sign * z``.
    """

    program: Program
    turn: tuple[float, ...]
    axis_sign: tuple[float, ...]


def planar(program: Program, tolerance: float = 1e-12) -> Planar | None:
    """The closed form of ``program`` if every rotation in it is about z and it measures origins
    only (no frame axis), else ``None``."""
    if not program.positions_only:
        return None
    z = np.array([0.0, 0.0, 1.0])
    turns, signs = [], []
    for step in program.joints:
        R = step.rotation
        if abs(R[2, 2] - 1.0) > tolerance or np.abs(R[:2, 2]).max() > tolerance or np.abs(R[2, :2]).max() > tolerance:
            return None
        turns.append(float(np.arctan2(R[1, 0], R[0, 0])))
        if step.motion == "revolute":
            if np.abs(np.abs(step.axis @ z) - 1.0) > tolerance:
                return None
            signs.append(float(np.sign(step.axis @ z)))
        else:
            signs.append(0.0)
    return Planar(program, tuple(turns), tuple(signs))


def planar_kinematics(model: Planar, q: np.ndarray) -> np.ndarray:
    """Endpoint positions ``y`` (N, K) of joint coordinates ``q`` (N, nq)."""
    program = model.program
    poses = []  # per joint step: (phi, cos phi, sin phi, origin (x, y, z)) after its motion
    for step, turn, sign in zip(program.joints, model.turn, model.axis_sign):
        phi, c, s, (x, y, z) = poses[step.parent] if step.parent >= 0 else (0.0, 1.0, 0.0, (0.0, 0.0, 0.0))
        x, y, z = _moved((x, y, z), c, s, step.translation)
        phi = phi + turn
        if turn != 0.0:
            c, s = np.cos(phi), np.sin(phi)
        qi = q[:, step.q_index]
        if step.motion == "revolute":
            phi = phi + sign * qi
            c, s = np.cos(phi), np.sin(phi)
        else:
            ax, ay, az = step.axis
            dx, dy = c * ax - s * ay, s * ax + c * ay
            x, y, z = x + qi * dx, y + qi * dy, z + qi * az
        poses.append((phi, c, s, (x, y, z)))
    K = len(program.endpoints) * len(program.coords)
    values = np.empty((q.shape[0], K))
    for e, endpoint in enumerate(program.endpoints):
        phi, c, s, (x, y, z) = poses[endpoint.parent] if endpoint.parent >= 0 else (0.0, 1.0, 0.0, (0.0, 0.0, 0.0))
        origin = _moved((x, y, z), c, s, endpoint.translation)
        for row, axis in enumerate(program.coords, start=e * len(program.coords)):
            values[:, row] = origin[axis]
    return values


def _moved(origin: tuple[Any, Any, Any], c: Any, s: Any, t: np.ndarray) -> tuple[Any, Any, Any]:
    """``origin + R_z t`` for ``R_z = [[c, -s], [s, c]]`` on x, y; zero components of ``t`` are
    skipped (adding ``0 * c`` changes no bit, so the value is the same)."""
    x, y, z = origin
    tx, ty, tz = (float(v) for v in t)
    if tx != 0.0:
        x, y = x + c * tx, y + s * tx
    if ty != 0.0:
        x, y = x - s * ty, y + c * ty
    return x, y, z + tz
