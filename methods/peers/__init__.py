"""Peer inverse-kinematics libraries wrapped as methods (the optional extra ``peers``).

``pink`` (:mod:`.pink_ik`, the ``pin-pink`` package: differential IK as a QP with Pinocchio's
configuration limits) and ``rtb-lm`` (:mod:`.rtb_ik`, the Robotics Toolbox's ``ik_LM``
Levenberg-Marquardt solver on an ETS built from the same geometry). Each solves every step of a
sequence for a plant that declares its Pinocchio model (the capability ``pinocchio`` of
:class:`workbench.model.plants.Capabilities`, a :class:`robots.Robot`), warm-started from the previous
step like ``pseudoinverse`` (:func:`workbench.interface.stepwise.solve_stepwise`).

A peer is available only where its library is installed (``pip install -e ".[peers]"``): a
method that could only fail would fill every study that asks for all methods (``compare``) with
failed rows. Each peer's module calls :func:`require` first, which checks the libraries with
``importlib.util.find_spec`` (so listing methods never imports them) and raises
:class:`~workbench.errors.MethodUnavailable` naming what is missing; the registry then leaves
the peer out, its reason in :func:`workbench.interface.registry.unavailable`.

Both peers read what a joint-space IK solver can express: per endpoint frame either every
component ``eq`` (a position target) or every component ``free`` (no task); a task with
inequalities, a don't-care on one axis of a frame, hard constraints on ``x``, criteria, or a plant
without a Pinocchio model gives a ``failed`` Solution that names the reason
(:class:`Unsupported`).
"""

from __future__ import annotations

import importlib.util
from typing import TYPE_CHECKING

import numpy as np

from workbench.errors import MethodUnavailable
from workbench.interface.method import KnownFailure
from workbench.model.constraints import StepConstraint
from workbench.model.plants import capabilities
from workbench.model.task import Task

if TYPE_CHECKING:
    from robots import Robot

REQUIREMENTS = {"pink": ("pink", "qpsolvers"), "rtb-lm": ("roboticstoolbox", "spatialmath")}
"""The modules each peer needs, by method name."""


class Unsupported(Exception):
    """A task the peer's IK formulation cannot express; the message says what."""


def require(name: str) -> None:
    """:class:`MethodUnavailable` unless every module peer ``name`` needs is installed."""
    absent = [module for module in REQUIREMENTS[name] if importlib.util.find_spec(module) is None]
    if absent:
        raise MethodUnavailable(f"{name} needs {', '.join(absent)}: pip install -e '.[peers]'")


def peer_known_failures(method: str) -> dict[str, KnownFailure]:
    """A peer's known failures: on the standard tasks ``toy-linear``, whose plant has no Pinocchio
    model; on the robot tasks those whose targets are not whole positions (measured: both peers
    satisfy ``ur5-square`` on 10 of 10 seeds, drift 0.22 (pink) and 0.074 (rtb-lm))."""
    reason = f"{method} solves Pinocchio models; toy-linear's plant is the linear map y = C x"
    return {
        "toy-linear": KnownFailure(reason, status="failed"),
        # the robot tasks it cannot be asked for (it takes whole position targets per frame)
        "panda-circle": KnownFailure(f"{method} takes position targets; the tool's tilt is a frame axis", "failed"),
        "panda-pick-place": KnownFailure(
            f"{method} takes a whole position target per frame; the carry leaves the height a don't-care", "failed"
        ),
    }


def check_task(task: Task, method: str) -> Robot:
    """The task's plant as a Pinocchio model if ``method`` can solve the task, else
    :class:`Unsupported`."""
    robot = capabilities(task.plant).pinocchio
    if robot is None:
        raise Unsupported(f"{method} solves Pinocchio plants only; {task.plant.name!r} declares no Pinocchio model")
    if task.constraints or task.criteria:
        raise Unsupported(f"{method} has no hard constraints on x or optimality criteria")
    axes = [c for c in robot.components if c not in "xyz"]
    if axes:
        measured = " ".join(axes)
        raise Unsupported(f"{method} takes position targets here; {task.plant.name!r} measures frame axes ({measured})")
    return robot


def frame_targets(robot: Robot, step: StepConstraint, y: np.ndarray) -> dict[int, np.ndarray]:
    """Per constrained endpoint frame (index into ``robot.frames``), its target components
    ``coords`` (workspace units), for the constraint in force at ``y`` (a button picks its
    endpoint); :class:`Unsupported` unless each frame's components are all ``eq`` or all ``free``."""
    constraint = step.resolve(y)
    targets = {}
    for k, rows in enumerate(robot.endpoints):
        kinds = {constraint.kinds[i] for i in rows}
        if kinds == {"free"}:
            continue
        if kinds != {"eq"}:
            raise Unsupported(
                f"frame {robot.frames[k]!r} has components {sorted(kinds)}; a peer takes "
                "a position target (every component eq) or none (every one free)"
            )
        targets[k] = constraint.lower[list(rows)]
    return targets


def position(robot: Robot, frame: int, current: np.ndarray, target: np.ndarray) -> np.ndarray:
    """A 3-D position target for ``frame``: ``target`` on the measured axes ``robot.coords``, the
    frame's ``current`` world position (3,) on the others (fixed for the planar arms)."""
    out = np.array(current, dtype=float)
    out[["xyz".index(c) for c in robot.components]] = target
    return out
