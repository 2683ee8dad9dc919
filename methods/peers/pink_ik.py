"""``pink``: differential inverse kinematics with pink (``pin-pink``), step by step.

Per step, warm-started from the previous posture, pink iterations in joint coordinates ``q``::

    v = argmin_v  sum_frames |J_f v - e_f|^2 + damping |v|^2   s.t. the configuration limits
    q <- q + v dt

with one ``FrameTask`` (position cost 1, orientation cost 0) per constrained endpoint frame and,
with ``limits``, pink's ``ConfigurationLimit`` on the Robot model's joint limits (the interval the
articulation maps [-1, 1] onto), so every posture stays within the bounds. The QP is solved by
``solver`` through qpsolvers. Postures are returned in articulatory units ``x`` (the
articulation's inverse map).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from methods.peers import Unsupported, check_task, frame_targets, peer_known_failures, position, require
from workbench.interface.parameters import check_stepwise
from workbench.interface.stepwise import StepwiseMethod
from workbench.measure.residuals import step_error
from workbench.model.task import Task

require("pink")  # before anything else: without its library the method is unavailable, not broken


@dataclass(frozen=True)
class PinkParams:
    """Parameters of :class:`PinkIK`.

    Attributes:
        max_iterations: pink iterations per step, >= 1.
        tolerance: Stop a step when its error is below this, workspace units.
        dt: Integration time step of each iteration, in [s] (pink's velocity is integrated over it).
        damping: pink's Levenberg-Marquardt damping of the QP (its default, 1e-12).
        limits: Whether the QP holds pink's ``ConfigurationLimit``.
        limit_gain: ``config_limit_gain`` of that limit (pink's default 0.5), in (0, 1].
        solver: The qpsolvers backend.
        start: First posture of each sequence: the centre of the bounds, or uniform random.
    """

    max_iterations: int = 100
    tolerance: float = 1e-9
    dt: float = 1.0
    damping: float = 1e-12
    limits: bool = True
    limit_gain: float = 0.5
    solver: str = "daqp"
    start: Literal["center", "random"] = "center"

    def __post_init__(self) -> None:
        check_stepwise(self)
        if not self.dt > 0:
            raise ValueError(f"dt must be > 0, got {self.dt}")
        if not self.damping >= 0:
            raise ValueError(f"damping must be >= 0, got {self.damping}")
        if not 0 < self.limit_gain <= 1:
            raise ValueError(f"limit_gain must be in (0, 1], got {self.limit_gain}")


class PinkIK(StepwiseMethod):
    """pink's QP-based differential IK per step, with the model's configuration limits."""

    Params = PinkParams
    known_failures = peer_known_failures("pink")
    failures = (Unsupported,)

    def setup(self, task: Task) -> None:
        """Import pink and its QP solvers (a process's first import takes about a second)."""
        import pink  # noqa: F401
        import pink.tasks  # noqa: F401
        import qpsolvers  # noqa: F401

    def solve_step(self, task: Task, step, x_prev: np.ndarray) -> list[np.ndarray]:
        """One step alone, with a step solver built for it (:meth:`step_solver`)."""
        return self.step_solver(task, 0)(task, step, x_prev)

    def step_solver(self, task: Task, seed: int):
        """The per-step solver of ``task`` (pink's configuration limits on the Robot's model), or
        :class:`Unsupported` when pink cannot take the task or its QP solver is missing."""
        import pinocchio as pin
        import qpsolvers
        from pink.limits import ConfigurationLimit

        robot = check_task(task, "pink")
        if self.params.solver not in qpsolvers.available_solvers:
            known = ", ".join(qpsolvers.available_solvers) or "none"
            raise Unsupported(f"QP solver {self.params.solver!r} is not installed; available: {known}")
        data = robot.model.createData()
        limits = [ConfigurationLimit(robot.model, self.params.limit_gain)] if self.params.limits else []

        def solve_step(task: Task, step, x_prev: np.ndarray) -> list[np.ndarray]:
            return self._solve_step(task, step, x_prev, robot, data, limits, pin)

        return solve_step

    def _solve_step(self, task: Task, step, x_prev: np.ndarray, robot, data, limits, pin) -> list[np.ndarray]:
        """pink iterations for one step from ``x_prev``; the postures after each iteration."""
        import pink
        from pink.exceptions import PinkError
        from pink.tasks import FrameTask

        p = self.params
        q = robot.to_joint(x_prev)
        configuration = pink.Configuration(robot.model, data, q, copy_data=False)
        tasks = []
        for k, target in frame_targets(robot, step, robot.fk(x_prev)).items():
            frame = robot.frames[k]
            frame_task = FrameTask(frame, position_cost=1.0, orientation_cost=0.0)
            current = configuration.get_transform_frame_to_world(frame).translation
            frame_task.set_target(pin.SE3(np.eye(3), position(robot, k, current, target)))
            tasks.append(frame_task)
        path: list[np.ndarray] = []
        x = x_prev
        for _ in range(p.max_iterations):
            if not tasks or step_error(task, step, x) <= p.tolerance:
                break
            try:
                velocity = pink.solve_ik(configuration, tasks, p.dt, solver=p.solver, damping=p.damping, limits=limits)
            except PinkError as error:
                raise Unsupported(f"pink failed: {error}") from None
            configuration.integrate_inplace(velocity, p.dt)
            x = np.clip(robot.to_articulatory(configuration.q), robot.lower, robot.upper)
            path.append(x)
        return path or [x]
