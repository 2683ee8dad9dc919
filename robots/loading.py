"""Finding robots: the registered plants by name (the paper's, built in code, and real arms shipped as
URDF files), or a user's URDF."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pinocchio as pin

from robots.articulation import Articulation
from robots.errors import RobotError
from robots.kinematics import check_joints
from robots.models import BUILDERS
from robots.robot import Robot
from robots.urdf import read_urdf

DESCRIPTIONS = Path(__file__).parent / "descriptions"
"""The folder of the shipped URDF files, ``<name>.urdf`` (kinematics only; each file's header
gives its source and licence)."""

DESCRIBED = {"panda": "panda_link8", "ur5": "tool0"}
"""The real arms shipped in :data:`DESCRIPTIONS`, by name, with their endpoint frame: the Franka
Panda's flange and the UR5's tool0. Their targets are the frame's origin, "xyz" in metres in the
URDF's root link (panda_link0, base_link); their units map [-1, 1] linearly onto the URDF's joint
limits."""


def available() -> list[str]:
    """Names of the registered robots, sorted."""
    return sorted([*BUILDERS, *DESCRIBED])


def load(name: str, coords: str | Sequence[str] | None = None) -> Robot:
    """A fresh instance of the registered robot ``name`` (see :func:`available`), measuring its
    endpoint frames' components ``coords`` (:data:`robots.robot.COMPONENTS`, e.g. ``"x y z Zz"``)
    instead of its own (``"xy"`` for the paper's arms, ``"xyz"`` for the real ones)."""
    if name in BUILDERS:
        robot = BUILDERS[name]()
        return robot if coords is None else Robot(robot.model, robot.frames, coords, robot.articulation, robot.name)
    if name in DESCRIBED:
        return from_urdf(DESCRIPTIONS / f"{name}.urdf", DESCRIBED[name], coords or "xyz", name=name)
    raise RobotError(f"there is no robot {name!r}; the robots are: {', '.join(available())}.")


def from_urdf(
    path: str | Path,
    frames: str | Sequence[str],
    coords: str = "xyz",
    articulation: Articulation | None = None,
    name: str | None = None,
) -> Robot:
    """The robot of the URDF file ``path`` whose targets are the origins of ``frames``.

    Args:
        path: A URDF file with revolute and prismatic joints only (fixed joints are merged).
        frames: Endpoint frame name(s) (links or joints of the file), in target order.
        coords: The components measured per frame (:data:`robots.robot.COMPONENTS`): world axes of
            its origin ("xyz", "xy"), and world components of its own axes ("x y z Zz").
        articulation: The map from articulatory units to joint coordinates, in Pinocchio's joint
            order; by default each unit maps [-1, 1] linearly onto its joint's URDF limits.
        name: The robot's name; by default the URDF's robot name.
    """
    model = read_urdf(path)
    if articulation is None:
        check_joints(model)
        articulation = _from_limits(model, path)
    return Robot(model, frames, coords, articulation, name)


def _from_limits(model: pin.Model, path: str | Path) -> Articulation:
    """Linear units onto the URDF limits; RobotError for a joint whose limits are unusable."""
    lower, upper = model.lowerPositionLimit, model.upperPositionLimit
    largest = np.finfo(float).max
    for joint_id in range(1, model.njoints):
        i = model.joints[joint_id].idx_q
        if not (-largest < lower[i] < upper[i] < largest):
            raise RobotError(
                f"joint {model.names[joint_id]!r} in {path} has no usable limits "
                f"([{lower[i]:g}, {upper[i]:g}]); pass articulation= to map its unit."
            )
    return Articulation.linear_from_limits(lower, upper)
