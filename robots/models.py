"""The paper's plants, built in code as Pinocchio models (geometry: docs/tasks.md, "Plants").

All three live in the world's x-y plane (revolute joints about z) and measure coords "xy". Their
articulatory units are the paper's: base translations t = 0.5 * (x1, x2) in workspace units and
joint angles theta_k = asin(x_k) in radians (except planar-2link's elbow, see there). Joint angles
are relative: each link's angle adds to its parent's.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
import pinocchio as pin

from robots.articulation import Articulation
from robots.robot import Robot

BASE = Articulation.linear([0.5, 0.5])
"""The manipulators' base units: q = 0.5 * x, so the base moves within [-0.5, 0.5]^2."""

HALF_TURN = pin.SE3(np.diag([-1.0, -1.0, 1.0]), np.zeros(3))
"""A rotation of pi about z, written exactly (no 1e-16 residue from cos(pi), sin(pi))."""


def manipulator_1() -> Robot:
    """Manipulator I: the paper's one-armed plant, six units, target (tip x, tip y).

    A base prismatic along world x ("base_x", unit 1) and then y ("base_y", unit 2), then four
    revolute joints about z ("joint_1".."joint_4", units 3-6, the first at the base) with links of
    0.1 each; at zero angles the arm extends along +x, so x = 0 puts the tip at (0.4, 0).
    """
    model = _model("manipulator-1")
    base = _base(model)
    _arm(model, base, "joint", [0.1] * 4, pin.SE3.Identity(), "tip")
    return Robot(model, ("tip",), "xy", Articulation.concatenate(BASE, Articulation.asin(4)))


def manipulator_2() -> Robot:
    """Manipulator II: two arms on one base, six units, target (A x, A y, B x, B y).

    The base of Manipulator I (units 1-2); arm A ("arm_a_1", "arm_a_2", units 3-4) and arm B
    ("arm_b_1", "arm_b_2", units 5-6) both hang from the base origin, with links of 0.2 each.
    Arm B's first joint is placed with a rotation of pi about z, so at zero angles A extends along
    +x and B along -x (x = 0 puts the tips at (0.4, 0) and (-0.4, 0)) while both measure angles
    counterclockwise, as A does.
    """
    model = _model("manipulator-2")
    base = _base(model)
    _arm(model, base, "arm_a", [0.2, 0.2], pin.SE3.Identity(), "tip_a")
    _arm(model, base, "arm_b", [0.2, 0.2], HALF_TURN, "tip_b")
    return Robot(model, ("tip_a", "tip_b"), "xy", Articulation.concatenate(BASE, Articulation.asin(4)))


def planar_2link() -> Robot:
    """Planar 2-link: the non-redundant control, two units, target (tip x, tip y).

    A fixed base at the origin, shoulder "joint_1" and elbow "joint_2" about z with links 0.5 and
    0.4. theta_1 = asin(x1) in [-pi/2, pi/2]; theta_2 = (pi/4) * (x2 + 1) in [0, pi/2], one elbow
    branch only, so every reachable target has exactly one solution. x = (0, -1) puts the tip at
    (0.9, 0).
    """
    model = _model("planar-2link")
    _arm(model, 0, "joint", [0.5, 0.4], pin.SE3.Identity(), "tip")
    articulation = Articulation.concatenate(Articulation.asin(1), Articulation.linear([np.pi / 4], np.pi / 4))
    return Robot(model, ("tip",), "xy", articulation)


BUILDERS: dict[str, Callable[[], Robot]] = {
    "manipulator-1": manipulator_1,
    "manipulator-2": manipulator_2,
    "planar-2link": planar_2link,
}
"""The registered plants by name."""


def _model(name: str) -> pin.Model:
    model = pin.Model()
    model.name = name
    return model


def _base(model: pin.Model) -> int:
    """Prismatic joints along world x then y at the origin; returns the y joint's id."""
    base_x = model.addJoint(0, pin.JointModelPX(), pin.SE3.Identity(), "base_x")
    return model.addJoint(base_x, pin.JointModelPY(), pin.SE3.Identity(), "base_y")


def _arm(
    model: pin.Model,
    parent: int,
    prefix: str,
    lengths: Sequence[float],
    placement: pin.SE3,
    tip: str,
) -> None:
    """A serial chain of revolute z joints ``<prefix>_1``.. with links ``lengths`` along local x.

    The first joint sits at ``placement`` in ``parent``'s frame, each next one at the end of the
    previous link; the endpoint frame ``tip`` closes the last link.
    """
    joint = parent
    for k, offset in enumerate([placement, *(_along_x(length) for length in lengths[:-1])], 1):
        joint = model.addJoint(joint, pin.JointModelRZ(), offset, f"{prefix}_{k}")
    model.addFrame(pin.Frame(tip, joint, _along_x(lengths[-1]), pin.FrameType.OP_FRAME))


def _along_x(length: float) -> pin.SE3:
    return pin.SE3(np.eye(3), np.array([length, 0.0, 0.0]))
