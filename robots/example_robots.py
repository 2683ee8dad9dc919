"""Robots by name from example-robot-data, the Pinocchio project's collection of real robot
descriptions, when the optional extra is installed (``pip install -e '.[robots]'``)::

    robots.load("erd:panda")        # the Franka Panda of example-robot-data, endpoint panda_link8
    plant = "erd:ur5"               # in a task file

Every name here carries the prefix :data:`PREFIX`, also where it does not clash with the
repository's own robots (``robots/descriptions/``): a name then means one description whether
or not the extra is installed, a task file says where its robot comes from, and a robot the
repository adds later cannot change what an existing task file loads. The catalogue
(:data:`ARMS`) holds the package's fixed-base arms, each with its endpoint frame and the gripper
joints held still (the workbench moves the arm; a finger's coordinate would be a unit that moves
no endpoint). Only kinematics are read (no meshes): the joints' placements, axes and position
limits, mapped onto articulatory units as :func:`robots.from_urdf` maps a URDF's.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import cache
from importlib import metadata
from pathlib import Path

import numpy as np
import pinocchio as pin

from robots.articulation import Articulation
from robots.errors import RobotError
from robots.robot import Robot

PREFIX = "erd:"
"""What every example-robot-data robot's name starts with: ``erd:panda``."""

DISTRIBUTION = "example-robot-data"
INSTALL = "pip install -e '.[robots]'"
"""How to install the extra (``pyproject.toml``'s ``robots``), as the messages say it."""

ROBOTS_FOLDER = "cmeel.prefix/share/example-robot-data/robots"
"""Where the distribution keeps its descriptions, relative to its install location."""


@dataclass(frozen=True)
class Description:
    """One arm of example-robot-data as the workbench loads it.

    Attributes:
        urdf: The URDF file, relative to the package's robots folder.
        frame: The endpoint frame: its origin is the target, in metres in the URDF's root link.
        held: Joints held at 0 (clamped into their limits) and removed from the model: grippers.
        about: What the arm is, in a few words.
    """

    urdf: str
    frame: str
    held: tuple[str, ...] = ()
    about: str = ""


ARMS = {
    "panda": Description(
        "panda_description/urdf/panda.urdf",
        "panda_link8",
        ("panda_finger_joint1", "panda_finger_joint2"),
        "Franka Emika Panda; the flange, as the repository's panda",
    ),
    "ur3": Description("ur_description/urdf/ur3_robot.urdf", "tool0", about="Universal Robots UR3"),
    "ur5": Description("ur_description/urdf/ur5_robot.urdf", "tool0", about="Universal Robots UR5; elbow +-pi"),
    "ur10": Description("ur_description/urdf/ur10_robot.urdf", "tool0", about="Universal Robots UR10"),
    "xarm7": Description("xarm_description/urdf/xarm7.urdf", "link_eef", about="UFactory xArm 7"),
    "z1": Description("z1_description/urdf/z1.urdf", "link06", ("jointGripper",), "Unitree Z1; its last link"),
    "so101": Description(
        "so_arm_description/urdf/so101.urdf", "gripper_frame_link", ("gripper",), "the SO-101 arm of LeRobot"
    ),
    "finger-edu": Description(
        "finger_edu_description/robots/finger_edu.urdf", "finger_tip_link", about="the TriFinger edu finger"
    ),
}
"""The fixed-base arms of example-robot-data, by name without :data:`PREFIX`."""


def names() -> list[str]:
    """Every robot name of :data:`ARMS`, with :data:`PREFIX`, sorted (installed or not)."""
    return sorted(PREFIX + name for name in ARMS)


def version() -> str | None:
    """The installed example-robot-data's version, or ``None`` if it is not installed."""
    try:
        return metadata.version(DISTRIBUTION)
    except metadata.PackageNotFoundError:
        return None


@cache
def folder() -> Path:
    """The installed package's robots folder; :class:`RobotError` saying how to install it."""
    if version() is None:
        raise RobotError(f"the example-robot-data robots need the package example-robot-data: {INSTALL}.")
    path = Path(str(metadata.distribution(DISTRIBUTION).locate_file(ROBOTS_FOLDER)))
    if not path.is_dir():
        raise RobotError(f"example-robot-data {version()} is installed but has no folder {ROBOTS_FOLDER}.")
    return path


def description(name: str) -> Description:
    """The :class:`Description` of ``erd:NAME``; :class:`RobotError` for another name (the closest
    one suggested) or when the package is not installed."""
    import difflib

    arm = ARMS.get(name.removeprefix(PREFIX)) if name.startswith(PREFIX) else None
    if arm is None:
        close = difflib.get_close_matches(name, names(), n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise RobotError(f"there is no robot {name!r}{hint}; example-robot-data's are: {', '.join(names())}.")
    folder()
    return arm


def urdf_path(name: str) -> Path:
    """The URDF file of ``erd:NAME`` in the installed package."""
    return folder() / description(name).urdf


def load(name: str, coords: str | Sequence[str] | None = None) -> Robot:
    """The robot ``erd:NAME`` (:data:`ARMS`), measuring its endpoint frame's components ``coords``
    (``"xyz"`` by default, metres); its units map [-1, 1] linearly onto the URDF's joint limits."""
    arm = description(name)
    model = _model(name)
    articulation = Articulation.linear_from_limits(model.lowerPositionLimit, model.upperPositionLimit)
    return Robot(model, arm.frame, coords or "xyz", articulation, name)


@cache
def _model(name: str) -> pin.Model:
    """The Pinocchio model of ``erd:NAME``, its :attr:`Description.held` joints removed (read once;
    :class:`Robot` keeps a copy)."""
    arm = description(name)
    model = pin.buildModelFromUrdf(str(urdf_path(name)))
    missing = [joint for joint in arm.held if not model.existJointName(joint)]
    if missing:
        raise RobotError(f"{urdf_path(name)} has no joint {missing[0]!r} to hold; is example-robot-data too old?")
    if not arm.held:
        return model
    ids = [model.getJointId(joint) for joint in arm.held]
    q = np.clip(np.zeros(model.nq), model.lowerPositionLimit, model.upperPositionLimit)
    return pin.buildReducedModel(model, ids, q)
