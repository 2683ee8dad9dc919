"""URDF export and import of the robots' Pinocchio models."""

from __future__ import annotations

import contextlib
import os
import sys
import tempfile
import threading
import xml.etree.ElementTree as ET
from collections.abc import Iterator, Sequence
from pathlib import Path

import numpy as np
import pinocchio as pin

from robots.errors import RobotError
from robots.kinematics import check_joint_count, joint_motion

ROOT_LINK = "base_link"
"""Name of the URDF link fixed to the world (Pinocchio's universe)."""


def read_urdf(path: str | Path) -> pin.Model:
    """The Pinocchio model of the URDF file ``path``; RobotError if it is missing or invalid, if
    a joint has a ``<mimic>`` element (see :func:`_refuse_mimic`), or if it has more joints than
    :data:`robots.kinematics.MAX_JOINTS` (Pinocchio's parser would overflow the stack on a long
    chain).

    The parser (urdfdom) writes its reasons to file descriptor 2; they are captured while it
    parses, and the first becomes the RobotError's reason (what it writes on a success, such as a
    warning, is dropped)."""
    path = Path(path)
    if not path.is_file():
        raise RobotError(f"there is no URDF file at {path}.")
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as error:
        raise RobotError(f"the URDF {path} is not well-formed XML: {error}.") from None
    _refuse_mimic(root, path)
    # before Pinocchio's parser, which recurses once per link: every joint counts, fixed ones too
    check_joint_count(sum(1 for _ in root.iter("joint")), f"the URDF {path} (fixed joints included)")
    with _native_stderr() as parser_output:
        try:
            return pin.buildModelFromUrdf(str(path))
        except (RuntimeError, ValueError) as error:
            failure = str(error)
    reason = first_reason(parser_output.text) or failure
    raise RobotError(f"Pinocchio could not read the URDF {path}: {reason}")


class _Captured:
    """What :func:`_native_stderr` captured: ``text``, set when the block ends."""

    text = ""


_STDERR_LOCK = threading.Lock()
"""File descriptor 2 is the process's: one capture at a time, or two threads would restore each
other's redirection."""


@contextlib.contextmanager
def _native_stderr() -> Iterator[_Captured]:
    """Capture what is written to file descriptor 2 in the block (urdfdom's C++ messages, which
    Python's ``sys.stderr`` never sees) into a temporary file, restoring the descriptor after."""
    captured = _Captured()
    with _STDERR_LOCK, tempfile.TemporaryFile() as capture:
        sys.stderr.flush()
        saved = os.dup(2)
        os.dup2(capture.fileno(), 2)
        try:
            yield captured
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            capture.seek(0)
            captured.text = capture.read().decode("utf-8", errors="replace")


def first_reason(output: str) -> str:
    """The first reason urdfdom gives in ``output`` (its ``Error:`` lines, each followed by an
    ``at line N in file.cpp`` line), as one sentence; "" if it gave none."""
    for line in output.splitlines():
        if line.startswith("Error:"):
            reason = " ".join(line.removeprefix("Error:").split()).rstrip(".")
            if reason:
                return f"{reason}."
    return ""


def _refuse_mimic(robot: ET.Element, path: Path) -> None:
    """RobotError for the first joint of the URDF element ``robot`` that mimics another.

    A mimic joint follows another joint (``q = multiplier * q_other + offset``), so it is not a
    unit of its own; Pinocchio reads it as an independent joint unless asked otherwise, and the
    workbench's one-unit-per-coordinate articulation cannot express the coupling, so it is refused
    rather than silently freed.
    """
    for joint in robot.iter("joint"):
        mimic = joint.find("mimic")
        if mimic is not None:
            raise RobotError(
                f"joint {joint.get('name')!r} in {path} mimics joint {mimic.get('joint')!r}, which the workbench "
                "does not support; make it fixed, or remove its <mimic> element to make it a unit of its own."
            )


def write_urdf(path: str | Path, model: pin.Model, frames: Sequence[str], name: str) -> Path:
    """Write ``model`` with endpoint ``frames`` as the URDF robot ``name`` at ``path``.

    Each joint becomes a ``revolute`` or ``prismatic`` joint with its placement (origin xyz in
    workspace units, rpy in radians), axis and limits (the model's position, effort and velocity
    limits) and a massless child link ``<joint>_link``; the world is the link :data:`ROOT_LINK`;
    each endpoint frame becomes a link of its own name on a fixed joint ``<frame>_joint``.

    urdfdom orders sibling joints by name, so Pinocchio could number a tree's branches differently
    on reading the file back; the file is read back here, and if the joint order changed it is
    removed and RobotError raised (rename the branches' joints so they sort in model order).
    """
    path = Path(path)
    robot = ET.Element("robot", name=name)
    link_of = {0: ROOT_LINK}
    ET.SubElement(robot, "link", name=ROOT_LINK)
    for joint_id in range(1, model.njoints):
        motion, axis = joint_motion(model, joint_id)
        joint_name = model.names[joint_id]
        link_of[joint_id] = f"{joint_name}_link"
        ET.SubElement(robot, "link", name=link_of[joint_id])
        parent = link_of[model.parents[joint_id]]
        joint = _joint(robot, joint_name, motion, parent, link_of[joint_id])
        _origin(joint, model.jointPlacements[joint_id])
        ET.SubElement(joint, "axis", xyz=_numbers(axis))
        iq, iv = model.joints[joint_id].idx_q, model.joints[joint_id].idx_v
        ET.SubElement(
            joint,
            "limit",
            lower=_numbers([model.lowerPositionLimit[iq]]),
            upper=_numbers([model.upperPositionLimit[iq]]),
            effort=_numbers([model.effortLimit[iv]]),
            velocity=_numbers([model.velocityLimit[iv]]),
        )
    for frame_name in frames:
        frame = model.frames[model.getFrameId(frame_name)]
        ET.SubElement(robot, "link", name=frame_name)
        parent = link_of[frame.parentJoint]
        joint = _joint(robot, f"{frame_name}_joint", "fixed", parent, frame_name)
        _origin(joint, frame.placement)
    for tag in ("link", "joint"):
        names = [element.get("name") for element in robot.iter(tag)]
        clashes = sorted({n for n in names if names.count(n) > 1})
        if clashes:
            raise RobotError(f"the URDF would repeat the {tag} name(s) {clashes}; rename them.")
    tree = ET.ElementTree(robot)
    ET.indent(tree)
    tree.write(path, encoding="utf-8", xml_declaration=True)
    written = list(read_urdf(path).names)
    if written != list(model.names):
        path.unlink()
        raise RobotError(
            f"Pinocchio reads the URDF's joints in the order {written[1:]}, not "
            f"{list(model.names)[1:]}; rename sibling branches so their joints sort in model order."
        )
    return path


def _joint(robot: ET.Element, name: str, kind: str, parent: str, child: str) -> ET.Element:
    joint = ET.SubElement(robot, "joint", name=name, type=kind)
    ET.SubElement(joint, "parent", link=parent)
    ET.SubElement(joint, "child", link=child)
    return joint


def _origin(joint: ET.Element, placement: pin.SE3) -> None:
    rpy = pin.rpy.matrixToRpy(placement.rotation)
    ET.SubElement(joint, "origin", xyz=_numbers(placement.translation), rpy=_numbers(rpy))


def _numbers(values: Sequence[float] | np.ndarray) -> str:
    """Space-separated shortest round-trip decimals (repr), so the file loses no precision."""
    return " ".join(repr(float(v)) for v in values)
