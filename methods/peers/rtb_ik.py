"""``rtb-lm``: the Robotics Toolbox's Levenberg-Marquardt IK (``ETS.ik_LM``), step by step.

The Robot's Pinocchio model is turned into one elementary-transform sequence (ETS) per endpoint
frame (:func:`chain`), from its joint placements and joint types, with the model's joint limits as
``qlim``. Per step, warm-started from the previous posture, ``ik_LM`` solves for the one
constrained frame's position (mask on the measured translation axes, rotation free) over the joints
of that frame's chain; the other joints keep their values. ``ik_LM`` stops when
``E = 1/2 |e|^2 < tol``, so ``tol = 1/2 tolerance^2``; with ``joint_limits`` it rejects a solution
outside ``qlim``. A rejected or failed search restarts from a random ``q`` within ``qlim`` (up to
``searches`` searches in all), drawn here from the seed: ``ik_LM``'s own restarts draw from an
unseeded generator, so each call is given one search only. A returned angle
outside the joint limits cannot be written in articulatory units (``x = sin(q)`` would fold it
back), so it is clipped to the limit and the workbench measures the error that leaves.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from methods.peers import Unsupported, check_task, frame_targets, peer_known_failures, position, require
from workbench.interface.stepwise import StepwiseMethod, performer, repeated
from workbench.measure.solution import Solution
from workbench.model.task import Task

if TYPE_CHECKING:
    from robots import Robot


require("rtb-lm")  # before anything else: without its library the method is unavailable, not broken


@dataclass(frozen=True)
class RtbLMParams:
    """Parameters of :class:`RtbLM` (``ik_LM``'s own defaults except ``tolerance``).

    Attributes:
        iterations: ``ilimit``, iterations per search, >= 1.
        searches: Searches per step (the first from the warm start, then random), >= 1.
        tolerance: Position error at which a step stops, workspace units (``tol = 1/2 tolerance^2``).
        joint_limits: Reject solutions outside the joint limits (and search again).
        k: The LM damping gain of ``method``.
        method: ``ik_LM``'s damping rule.
        start: First posture of each sequence: the centre of the bounds, or uniform random.
    """

    iterations: int = 30
    searches: int = 100
    tolerance: float = 1e-9
    joint_limits: bool = True
    k: float = 1.0
    method: Literal["chan", "wampler", "sugihara"] = "chan"
    start: Literal["center", "random"] = "center"

    def __post_init__(self) -> None:
        if self.iterations < 1 or self.searches < 1:
            raise ValueError(f"iterations and searches must be >= 1, got {self.iterations}, {self.searches}")
        if not self.tolerance > 0:
            raise ValueError(f"tolerance must be > 0, got {self.tolerance}")
        if not self.k > 0:
            raise ValueError(f"k must be > 0, got {self.k}")
        if self.method not in ("chan", "wampler", "sugihara"):
            raise ValueError(f"method must be chan, wampler or sugihara, got {self.method!r}")
        if self.start not in ("center", "random"):
            raise ValueError(f"start must be 'center' or 'random', got {self.start!r}")


@dataclass(frozen=True)
class Chain:
    """The ETS from the world to one endpoint frame and the joint coordinates it moves.

    Attributes:
        ets: The Robotics Toolbox ``ETS``; its joint variables are ``q[indices]``, in order.
        indices: Indices into the Robot's ``q`` of the chain's joint variables.
    """

    ets: Any
    indices: tuple[int, ...]


def _constant(rtb: Any, translation: np.ndarray, rotation: np.ndarray) -> list[Any]:
    """Constant ETs for a placement: translations along x, y, z, then the rotation."""
    out = [getattr(rtb.ET, f"t{axis}")(float(t)) for axis, t in zip("xyz", translation) if t != 0.0]
    if not np.allclose(rotation, np.eye(3), atol=1e-15):
        transform = np.eye(4)
        transform[:3, :3] = rotation
        out.append(rtb.ET.SE3(transform))
    return out


@cache
def chains(robot: Robot) -> tuple[Chain, ...]:
    """Per endpoint frame of ``robot``, its :class:`Chain`, from the compiled model."""
    import roboticstoolbox as rtb

    from robots.kinematics import compile_model

    frame_ids = [robot.model.getFrameId(frame) for frame in robot.frames]
    program = compile_model(robot.model, frame_ids, [0, 1, 2])
    lower, upper = robot.model.lowerPositionLimit, robot.model.upperPositionLimit
    out = []
    for endpoint in program.endpoints:
        path, step = [], endpoint.parent
        while step >= 0:
            path.append(program.joints[step])
            step = program.joints[step].parent
        ets, indices = [], []
        for joint in reversed(path):
            ets += _constant(rtb, joint.translation, joint.rotation)
            axis = int(np.flatnonzero(np.abs(joint.axis) > 0.5)[0])
            if not np.isclose(abs(joint.axis[axis]), 1.0):
                raise Unsupported("rtb-lm builds ETS for axis-aligned joints only")
            kind = "R" if joint.motion == "revolute" else "t"
            make = getattr(rtb.ET, f"{kind}{'xyz'[axis]}")
            limit = [lower[joint.q_index], upper[joint.q_index]]
            ets.append(make(qlim=limit, flip=bool(joint.axis[axis] < 0)))
            indices.append(joint.q_index)
        ets += _constant(rtb, endpoint.translation, np.eye(3))
        out.append(Chain(rtb.ETS(ets), tuple(indices)))
    return tuple(out)


class RtbLM(StepwiseMethod):
    """The Robotics Toolbox's ``ik_LM`` per step, on ETS chains of the Robot's model."""

    Params = RtbLMParams
    known_failures = peer_known_failures("rtb-lm")
    failures = (Unsupported,)
    deterministic = False  # a failed search restarts from a random posture

    def setup(self, task: Task) -> None:
        """Import the Robotics Toolbox and build (and cache) the ETS chains of the task's robot."""
        import roboticstoolbox  # noqa: F401

        try:
            chains(check_task(task, "rtb-lm"))
        except Unsupported:
            pass  # solve reports it, as a failed row

    def solve(self, task: Task, seed: int) -> Solution:
        solution = super().solve(task, seed)
        if solution.status == "ok":
            solution.info["seed"] = seed  # the repetition's restarts draw from it again
        return solution

    def repeat(self, task: Task, solutions: list[Solution], cycles: int) -> list[list[np.ndarray | None]]:
        """The step loop again, warm-started cycle after cycle (:func:`repeated`), its
        random restarts drawn from a generator seeded as the solve's was."""
        return [
            repeated(
                task, solution, cycles, performer(self.step_solver(task, solution.info["seed"])), self.deterministic
            )
            for solution in solutions
        ]

    def solve_step(self, task: Task, step, x_prev: np.ndarray) -> list[np.ndarray]:
        """One step alone, its restarts drawn from seed 0 (:meth:`step_solver`)."""
        return self.step_solver(task, 0)(task, step, x_prev)

    def step_solver(self, task: Task, seed: int):
        """The per-step solver of ``task`` on the Robot's ETS chains, its restarts drawn from
        ``seed``; :class:`Unsupported` when ``rtb-lm`` cannot take the task."""
        robot = check_task(task, "rtb-lm")
        robot_chains = chains(robot)
        rng = np.random.default_rng(seed)
        return lambda task, step, x: self._solve_step(robot, robot_chains, step, x, rng)

    def _solve_step(
        self, robot: Robot, robot_chains: tuple[Chain, ...], step, x_prev: np.ndarray, rng: np.random.Generator
    ) -> list[np.ndarray]:
        """``ik_LM`` searches for the step's constrained frame, the first from ``x_prev``."""
        targets = frame_targets(robot, step, robot.fk(x_prev))
        if not targets:
            return [x_prev]
        if len(targets) > 1:
            raise Unsupported(f"rtb-lm solves one frame per call; this step constrains {len(targets)} frames")
        ((k, target),) = targets.items()
        chain, p = robot_chains[k], self.params
        q = robot.to_joint(x_prev)
        indices = list(chain.indices)
        current = chain.ets.fkine(q[indices]).t
        goal = np.eye(4)
        goal[:3, 3] = position(robot, k, current, target)
        mask = np.zeros(6)
        mask[["xyz".index(c) for c in robot.components]] = 1.0
        lower, upper = robot.model.lowerPositionLimit[indices], robot.model.upperPositionLimit[indices]
        start = q[indices]
        for _ in range(p.searches):
            found = chain.ets.ik_LM(
                goal,
                q0=start,
                ilimit=p.iterations,
                slimit=1,
                tol=0.5 * p.tolerance**2,
                mask=mask,
                joint_limits=p.joint_limits,
                k=p.k,
                method=p.method,
            )
            if found.success:
                break
            start = rng.uniform(lower, upper)
        q[indices] = np.clip(found.q, lower, upper)
        return [np.clip(robot.to_articulatory(q), robot.lower, robot.upper)]
