"""The plant contract: a plant that implements only the protocol works with every method that
claims to support it, a declared capability is held to the protocol, and a plant that declares
a robot's capabilities takes the robot's fast paths."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

import robots
from robots import Articulation, Robot
from robots.errors import RobotError
from workbench import available, load_task, make, run
from workbench.errors import PlantError
from workbench.interface.registry import get
from workbench.model.constraints import TargetConstraint
from workbench.model.plants import (
    NO_CAPABILITIES,
    Capabilities,
    LinearPlant,
    Plant,
    capabilities,
    check_capabilities,
    drawable,
)
from workbench.model.task import Sequence, Task

IN_TREE = [name for name in available() if get(name).__module__.startswith("methods.")]
"""The registered methods of this repository (not the test doubles and plugins other tests add)."""
PEERS = ("pink", "rtb-lm")
LEARNERS = ("direct-inverse", "sequential-network")


class ThreeLinkArm:
    """A user's plant with nothing but the protocol: three links of 0.3 in the plane, each angle
    ``(pi / 2) x_k`` relative to the one before, the tip ``y``."""

    name, dof, target_dim = "three-link", 3, 2
    lower, upper = -np.ones(3), np.ones(3)
    endpoints = ((0, 1),)
    LINK, SCALE = 0.3, np.pi / 2

    def fk(self, x: np.ndarray) -> np.ndarray:
        angles = self.SCALE * np.cumsum(x, axis=-1)
        return self.LINK * np.stack([np.cos(angles).sum(-1), np.sin(angles).sum(-1)], axis=-1)

    def jacobian(self, x: np.ndarray) -> np.ndarray:
        angles = self.SCALE * np.cumsum(x, axis=-1)
        links = self.LINK * self.SCALE * np.stack([-np.sin(angles), np.cos(angles)], axis=-2)  # (..., 2, 3)
        return np.flip(np.cumsum(np.flip(links, -1), axis=-1), -1)  # column k: the links from k on turn with x_k

    def to_joint(self, x: np.ndarray) -> np.ndarray:
        return np.asarray(x, dtype=float)

    def casadi_fk(self):
        import casadi as ca

        x = ca.SX.sym("x", 3)
        angles = [self.SCALE * x[0]]
        for k in (1, 2):
            angles.append(angles[-1] + self.SCALE * x[k])
        y = self.LINK * ca.vertcat(sum(ca.cos(a) for a in angles), sum(ca.sin(a) for a in angles))
        return ca.Function("fk", [x], [y], ["x"], ["y"])

    def torch_fk(self, x):
        import torch

        angles = self.SCALE * torch.cumsum(x, dim=-1)
        return self.LINK * torch.stack([torch.cos(angles).sum(-1), torch.sin(angles).sum(-1)], dim=-1)


def test_a_plant_with_the_protocol_alone_declares_nothing_and_its_forms_agree():
    arm, linear = ThreeLinkArm(), LinearPlant(np.eye(2))
    for plant in (arm, linear):
        assert isinstance(plant, Plant) and capabilities(plant) is NO_CAPABILITIES and not drawable(plant)
        check_capabilities(plant)
    x = np.random.default_rng(0).uniform(-1, 1, (5, 3))
    h = 1e-6
    numeric = np.stack([(arm.fk(x + h * e) - arm.fk(x - h * e)) / (2 * h) for e in np.eye(3)], axis=-1)
    np.testing.assert_allclose(arm.jacobian(x), numeric, atol=1e-8)
    np.testing.assert_allclose(np.asarray(arm.casadi_fk()(x[0])).ravel(), arm.fk(x[0]), atol=1e-15)
    import torch

    np.testing.assert_allclose(arm.torch_fk(torch.from_numpy(x)).numpy(), arm.fk(x), atol=1e-15)


@pytest.mark.slow  # every method's solve on the general paths: 10-25 s
def test_every_method_works_with_a_plant_that_implements_only_the_protocol():
    """A cyclic square within the three-link arm's reach, through the protocol alone: the
    solvers satisfy it, the learners learn it (to their own accuracy), and the peers, which need
    a Pinocchio model, fail saying so."""
    corners = [[0.6, -0.1], [0.6, 0.1], [0.4, 0.1], [0.4, -0.1]]
    square = Sequence("square", tuple(TargetConstraint.build(c) for c in corners), cyclic=True)
    task = Task("three-link-square", ThreeLinkArm(), (square,))
    for name in IN_TREE:
        row = run(make(name), task, seed=0).row()
        if name in PEERS:
            assert row["status"] == "failed" and "Pinocchio" in row["message"], row
        elif name in LEARNERS:
            assert row["status"] in ("satisfied", "not_satisfied") and row["max_error"] < 0.5, row
        else:
            assert row["status"] == "satisfied", row


ARM = robots.load("manipulator-1")
LINEAR = Robot(ARM.model, ARM.frames, ARM.coords, Articulation.linear(np.full(6, 0.5)))
"""Manipulator I's model with linear units: the same shapes, another map from x."""


class Wrapped:
    """Manipulator I behind a user's plant class: the protocol passed on to the robot, and the
    capabilities this plant declares (none by default)."""

    def __init__(self, declared: Capabilities = NO_CAPABILITIES) -> None:
        self.capabilities = declared

    def __getattr__(self, name: str):
        return getattr(ARM, name)


@pytest.mark.parametrize(
    "declared, words",
    [
        (dict(batch_fk=lambda x: ARM.batch_fk(x) + 1e-6), "batch_fk differs"),
        (dict(batch_fk=lambda x: ARM.batch_fk(x) + 1e-14 * len(x)), "batch_fk gives a row other bits alone"),
        (dict(fk_jacobian=lambda x: (ARM.fk(x) + 1e-16, ARM.jacobian(x))), "fk_jacobian is not fk and jacobian"),
        (dict(compiled=capabilities(LINEAR).compiled), "compiled's fk differs"),
        (dict(articulation=LINEAR.articulation), "articulation.to_joint differs"),
        (dict(casadi_joint_fk=ARM.casadi_fk), "casadi_joint_fk differs"),
        (dict(link_points=lambda x: ARM.link_points(-x)), "link_points' last point differs"),
        (dict(link_points=lambda x: ARM.link_points(x) * 2), "link_points gives 2 polylines for 1 endpoints"),
        (dict(pinocchio=LINEAR), "pinocchio's fk differs"),
    ],
)
def test_a_declared_capability_that_is_not_the_protocol_is_caught(declared, words):
    check_capabilities(Wrapped(ARM.capabilities))
    with pytest.raises(PlantError, match=words):
        check_capabilities(Wrapped(replace(ARM.capabilities, **declared)))


def test_capabilities_are_declared_whole():
    with pytest.raises(RobotError, match="articulation and casadi_joint_fk together"):
        Capabilities(articulation=ARM.articulation)
    plant = ThreeLinkArm()
    plant.capabilities = {"batch_fk": plant.fk}
    with pytest.raises(PlantError, match="must be a robots.plant.Capabilities, not a dict"):
        capabilities(plant)


def test_a_plant_that_declares_a_robots_capabilities_takes_its_fast_paths():
    """Manipulator I behind a plant class of the user's: declaring the robot's capabilities, the
    robot's numbers to the bit (equality rows and compiled iterations in ``pseudoinverse``,
    joint coordinates in ``trajopt``) and its links drawn; declaring none, the general paths
    (``pseudoinverse`` in Python on Pinocchio's kinematics: the same postures to rounding)."""
    task = load_task("cyclic-square")
    dressed, bare = replace(task, plant=Wrapped(ARM.capabilities)), replace(task, plant=Wrapped())
    for name in ("trajopt", "pseudoinverse"):
        robot = run(make(name), task, 0).solution.x
        np.testing.assert_array_equal(run(make(name), dressed, 0).solution.x, robot)
    general = run(make("pseudoinverse"), bare, 0)
    assert general.metrics.status == "satisfied"
    np.testing.assert_allclose(general.solution.x, robot, rtol=0, atol=1e-9)
    assert drawable(Wrapped(ARM.capabilities)) and not drawable(Wrapped())
