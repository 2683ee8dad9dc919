"""Tests of the robots package: geometry against closed forms, backends against Pinocchio,
Jacobians against finite differences and autodiff, URDF round trips, and the error messages."""

import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest
import torch

import robots
from robots import Articulation, Robot, RobotError
from workbench.errors import WorkbenchError
from workbench.model.plants import capabilities, check_capabilities, load_plant
from workbench.model.taskfile import task_from_dict

ARM = robots.load("planar-2link")
PAPER_ROBOTS = ["manipulator-1", "manipulator-2", "planar-2link"]
REAL_ROBOTS = ["panda", "ur5"]
ORIENTED_ROBOTS = ["panda-tool", "manipulator-1-axes", "urdf-tree-axes"]
"""Robots that measure frame axes as well as origins (``Zz``: the world z of the frame's z axis)."""
ALL_ROBOTS = [*PAPER_ROBOTS, *REAL_ROBOTS, "urdf-tree", *ORIENTED_ROBOTS]

TREE_URDF = """<?xml version="1.0"?>
<robot name="urdf-tree">
  <link name="base"/>
  <link name="slider"/> <link name="upper"/> <link name="tool_a"/>
  <link name="tilted"/> <link name="carriage"/> <link name="tool_b"/>
  <joint name="a_slide" type="prismatic">
    <parent link="base"/> <child link="slider"/>
    <origin xyz="0.1 0.2 0.3" rpy="0.1 0.2 0.3"/> <axis xyz="1 0 0"/>
    <limit lower="-0.5" upper="0.7" effort="1" velocity="1"/>
  </joint>
  <joint name="a_tilt" type="revolute">
    <parent link="slider"/> <child link="upper"/>
    <origin xyz="0.3 0 0.1" rpy="0 0 0.4"/> <axis xyz="0 1 0"/>
    <limit lower="-1" upper="2" effort="1" velocity="1"/>
  </joint>
  <joint name="a_tool" type="fixed">
    <parent link="upper"/> <child link="tool_a"/> <origin xyz="0.2 0.1 -0.05"/>
  </joint>
  <joint name="b_skew" type="revolute">
    <parent link="base"/> <child link="tilted"/>
    <origin xyz="-0.2 0 0" rpy="0.5 -0.3 1.0"/> <axis xyz="0 1 1"/>
    <limit lower="-1.5" upper="1.5" effort="1" velocity="1"/>
  </joint>
  <joint name="b_slide" type="prismatic">
    <parent link="tilted"/> <child link="carriage"/>
    <origin xyz="0 0.25 0"/> <axis xyz="1 1 0"/>
    <limit lower="0" upper="0.4" effort="1" velocity="1"/>
  </joint>
  <joint name="b_turn" type="revolute">
    <parent link="carriage"/> <child link="tool_b"/>
    <origin xyz="0.1 0 0"/> <axis xyz="0 0 -1"/>
    <limit lower="-2" upper="1" effort="1" velocity="1"/>
  </joint>
</robot>
"""


def write(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


@pytest.fixture
def tree(tmp_path: Path) -> Robot:
    """A URDF tree with PX, RY, unaligned revolute and prismatic joints, and a -z revolute."""
    robot = robots.from_urdf(write(tmp_path, "tree.urdf", TREE_URDF), frames=("tool_a", "tool_b"))
    kinds = {joint.shortname() for joint in robot.model.joints[1:]}
    assert {"JointModelPX", "JointModelRY", "JointModelRevoluteUnaligned", "JointModelPrismaticUnaligned"} <= kinds
    return robot


@pytest.fixture(params=ALL_ROBOTS)
def robot(request: pytest.FixtureRequest) -> Robot:
    if request.param == "urdf-tree":
        return request.getfixturevalue("tree")
    if request.param == "urdf-tree-axes":
        tree = request.getfixturevalue("tree")
        return Robot(tree.model, tree.frames, "Zz x Yx Xy", tree.articulation, "urdf-tree-axes")
    if request.param == "panda-tool":
        return robots.load("panda", coords="x y z Zz Xx Yy")
    if request.param == "manipulator-1-axes":  # planar, but with axes: the general paths, not the closed form
        arm = robots.load("manipulator-1")
        return Robot(arm.model, arm.frames, "x y Xx Xy Zz", arm.articulation, "manipulator-1-axes")
    return robots.load(request.param)


def interior(robot: Robot, rng: np.random.Generator, n: int | None = None) -> np.ndarray:
    """Random articulatory vectors away from the bounds (where asin's derivative blows up)."""
    return rng.uniform(-0.95, 0.95, (robot.dof,) if n is None else (n, robot.dof))


# ------------------------------------------------------------------------------------- geometry


def planar_chain(base: np.ndarray, angles: np.ndarray, lengths: list[float]) -> np.ndarray:
    """Tip of a planar chain at ``base`` with relative angles and link lengths (closed form)."""
    absolute = np.cumsum(angles)
    return base + np.array([np.cos(absolute), np.sin(absolute)]) @ np.asarray(lengths)


def closed_form(name: str, x: np.ndarray) -> np.ndarray:
    if name == "manipulator-1":
        return planar_chain(0.5 * x[:2], np.arcsin(x[2:]), [0.1] * 4)
    if name == "manipulator-2":
        base = 0.5 * x[:2]
        arm_b = np.arcsin(x[4:]) + [np.pi, 0.0]
        return np.r_[planar_chain(base, np.arcsin(x[2:4]), [0.2, 0.2]), planar_chain(base, arm_b, [0.2, 0.2])]
    return planar_chain(np.zeros(2), [np.arcsin(x[0]), np.pi / 4 * (x[1] + 1)], [0.5, 0.4])


@pytest.mark.parametrize("name", PAPER_ROBOTS)
def test_fk_matches_closed_form(name: str) -> None:
    robot = robots.load(name)
    x = np.random.default_rng(1).uniform(-1, 1, (25, robot.dof))
    expected = np.array([closed_form(name, xn) for xn in x])
    np.testing.assert_allclose(robot.fk(x), expected, rtol=0, atol=1e-12)
    np.testing.assert_allclose(robot.fk(x[0]), expected[0], rtol=0, atol=1e-12)


@pytest.mark.parametrize(
    ("name", "x", "y"),
    [
        ("manipulator-1", np.zeros(6), [0.4, 0.0]),
        ("manipulator-1", [1, -1, 0, 0, 0, 0], [0.9, -0.5]),
        ("manipulator-1", [0, 0, 1, 0, 0, 0], [0.0, 0.4]),
        ("manipulator-2", np.zeros(6), [0.4, 0.0, -0.4, 0.0]),
        ("manipulator-2", [0, 0, 0, 0, 1, 0], [0.4, 0.0, 0.0, -0.4]),
        ("planar-2link", [0, -1], [0.9, 0.0]),
        ("planar-2link", [0, 1], [0.5, 0.4]),
        # The UR5 stretched: x = -(a2 + a3), y = d4 + d6, z = d1 - d5 (UR's DH, base_link's axes).
        ("ur5", np.zeros(6), [0.81725, 0.19145, -0.005491]),
    ],
)
def test_known_postures(name: str, x: list[float], y: list[float]) -> None:
    np.testing.assert_allclose(robots.load(name).fk(x), y, rtol=0, atol=1e-12)


def test_dimensions_and_bounds() -> None:
    two_arm = robots.load("manipulator-2")
    assert (two_arm.dof, two_arm.target_dim, two_arm.coords) == (6, 4, "xy")
    assert two_arm.frames == ("tip_a", "tip_b")
    assert two_arm.endpoints == ((0, 1), (2, 3))
    np.testing.assert_array_equal(two_arm.lower, -np.ones(6))
    np.testing.assert_array_equal(two_arm.upper, np.ones(6))
    np.testing.assert_allclose(two_arm.model.upperPositionLimit, [0.5, 0.5] + [np.pi / 2] * 4)
    assert robots.available() == sorted(PAPER_ROBOTS + REAL_ROBOTS)


def test_link_points_trace_the_arm() -> None:
    arm = robots.load("manipulator-1")
    (points,) = arm.link_points(np.zeros(6))
    np.testing.assert_allclose(points, [[0, 0], [0.1, 0], [0.2, 0], [0.3, 0], [0.4, 0]], atol=1e-15)
    x = np.random.default_rng(2).uniform(-1, 1, 6)
    (points,) = arm.link_points(x)
    assert points.shape == (5, 2)  # the base (moved by the prismatic joints) and four link ends
    np.testing.assert_allclose(points[0], 0.5 * x[:2], atol=1e-15)
    np.testing.assert_allclose(points[-1], arm.fk(x), atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(np.diff(points, axis=0), axis=1), 0.1)
    a, b = robots.load("manipulator-2").link_points(x)
    np.testing.assert_allclose([a[0], b[0]], [0.5 * x[:2]] * 2, atol=1e-15)
    assert a.shape == b.shape == (3, 2)


# -------------------------------------------------------------------------------- the real arms


def transform(rotation_x: float = 0.0, rotation_z: float = 0.0, along: tuple[float, float, float] = (0, 0, 0)):
    """The homogeneous (4, 4) of a turn about x, then one about z, then a translation (metres)."""
    cx, sx, cz, sz = np.cos(rotation_x), np.sin(rotation_x), np.cos(rotation_z), np.sin(rotation_z)
    turn_x = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    turn_z = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = turn_x @ turn_z, turn_x @ turn_z @ np.asarray(along, dtype=float)
    return T


def panda_flange(q: np.ndarray) -> np.ndarray:
    """Franka's table of Craig's modified DH parameters, row by row Rx(alpha) Tx(a) Rz(theta)
    Tz(d), the flange a last row at d = 0.107: panda_link8's pose in panda_link0."""
    a = [0, 0, 0, 0.0825, -0.0825, 0, 0.088, 0]
    d = [0.333, 0, 0.316, 0, 0.384, 0, 0, 0.107]
    alpha = np.array([0, -1, 1, 1, -1, 1, 1, 0]) * np.pi / 2
    T = np.eye(4)
    for a_k, d_k, alpha_k, theta_k in zip(a, d, alpha, [*q, 0.0]):
        T = T @ transform(alpha_k, 0, (a_k, 0, 0)) @ transform(0, theta_k, (0, 0, d_k))
    return T


def ur5_tool0(q: np.ndarray) -> np.ndarray:
    """Universal Robots' standard DH parameters of the UR5, joint by joint Rz(theta) Tz(d) Tx(a)
    Rx(alpha), in base_link (UR's base frame turned by pi about z): tool0's pose."""
    d = [0.089159, 0, 0, 0.10915, 0.09465, 0.0823]
    a = [0, -0.425, -0.39225, 0, 0, 0]
    alpha = np.array([1, 0, 0, 1, -1, 0]) * np.pi / 2
    T = transform(0, np.pi)
    for d_k, a_k, alpha_k, theta_k in zip(d, a, alpha, q):
        T = T @ transform(0, theta_k, (a_k, 0, d_k)) @ transform(alpha_k)
    return T


PUBLISHED = {  # the endpoint's pose by the DH table, the first joint's origin, the joint limits (rad)
    "panda": (
        panda_flange,
        [0, 0, 0.333],
        [-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973],
        [2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973],
    ),
    "ur5": (ur5_tool0, [0, 0, 0.089159], [-2 * np.pi] * 6, [2 * np.pi] * 6),
}


@pytest.mark.parametrize("name", REAL_ROBOTS)
def test_real_arms_match_their_published_dh_tables(name: str) -> None:
    """The endpoint frame's whole pose (its origin is y) at zero and random joint angles, the
    units spanning the published limits, and the drawing from the robot's root (its first link up to
    the first joint, where the published table starts) to the endpoint."""
    pose, base, q_min, q_max = PUBLISHED[name]
    robot = robots.load(name)
    q = np.vstack([np.zeros(robot.dof), np.random.default_rng(14).uniform(q_min, q_max, (5, robot.dof))])
    frame = robot.model.getFrameId(robot.frames[0])
    data = robot.model.createData()
    for q_n, y_n in zip(q, robot.joint_fk(q)):
        expected = pose(q_n)
        pin.framesForwardKinematics(robot.model, data, q_n)
        np.testing.assert_allclose(data.oMf[frame].homogeneous, expected, rtol=0, atol=1e-12)
        np.testing.assert_allclose(y_n, expected[:3, 3], rtol=0, atol=1e-12)
    np.testing.assert_allclose(robot.to_joint(np.stack([-np.ones(robot.dof), np.ones(robot.dof)])), [q_min, q_max])
    drawn = robot.link_points(np.zeros(robot.dof))[0]
    np.testing.assert_allclose(drawn[:2], [np.zeros(3), base], atol=1e-15)  # the root, then the first joint


@pytest.mark.parametrize("name", REAL_ROBOTS)
def test_frame_axis_components_are_the_columns_of_the_published_pose(name: str) -> None:
    """``Xx .. Zz`` are the world components of the endpoint frame's axes: the columns of the
    rotation of the DH chain's pose; ``Zz = -1`` is the tool pointing straight down."""
    pose, _, q_min, q_max = PUBLISHED[name]
    robot = robots.load(name, coords="Zz Xx x Yz Zx")
    assert robot.components == ("Zz", "Xx", "x", "Yz", "Zx") and robot.target_dim == 5
    q = np.random.default_rng(15).uniform(q_min, q_max, (5, robot.dof))
    for q_n, y_n in zip(q, robot.joint_fk(q)):
        R, origin = pose(q_n)[:3, :3], pose(q_n)[:3, 3]
        np.testing.assert_allclose(y_n, [R[2, 2], R[0, 0], origin[0], R[2, 1], R[0, 2]], rtol=0, atol=1e-12)
    assert capabilities(robot).link_points is None  # a polyline cannot end at an axis


def test_coords_name_known_distinct_components() -> None:
    arm = robots.load("manipulator-1")
    for coords in ("x y Zq", "x x", "", "xY", ["x", 3]):
        with pytest.raises(RobotError, match="coords must be distinct components"):
            Robot(arm.model, arm.frames, coords, arm.articulation)
    assert Robot(arm.model, arm.frames, ["y", "Zz"], arm.articulation).coords == "y Zz"


def test_real_arms_load_by_name_as_a_task_file_does() -> None:
    task = task_from_dict({"name": "t", "plant": "panda", "sequences": [{"targets": [[0.5, 0.0, 0.4]]}]})
    assert isinstance(task.plant, Robot) and task.plant.name == "panda"
    ur5 = load_plant("ur5")
    assert (ur5.dof, ur5.target_dim, ur5.frames, ur5.coords) == (6, 3, ("tool0",), "xyz")
    tool = load_plant({"robot": "panda", "coords": ["x", "y", "z", "Zz"]})
    assert (tool.name, tool.target_dim, tool.components) == ("panda", 4, ("x", "y", "z", "Zz"))
    for spec, words in (
        ({"robot": "panda", "coords": "x Zw"}, "plant.coords: coords must be distinct components"),
        ({"robot": "panda", "coords": 3}, "plant.coords must be a string or a list"),
        ({"robot": "pand"}, "pand"),
        ({"robot": "panda", "frames": ["x"]}, "frames"),
    ):
        with pytest.raises(WorkbenchError, match=words):
            load_plant(spec)


# ------------------------------------------------------------------------------------- backends


def test_every_robot_declares_every_capability_and_holds_to_it(robot: Robot) -> None:
    """The closed forms (``compiled``) only for a planar model; each capability held to the
    protocol (:func:`workbench.model.plants.check_capabilities`)."""
    declared = capabilities(robot)
    assert declared.pinocchio is robot and (declared.compiled is None) == (robot.name not in PAPER_ROBOTS)
    check_capabilities(robot)


def test_casadi_matches_pinocchio(robot: Robot) -> None:
    x = interior(robot, np.random.default_rng(3), 20)
    fk = robot.casadi_fk()
    assert fk is robot.casadi_fk()
    assert (fk.name(), fk.size1_in(0), fk.size1_out(0)) == ("fk", robot.dof, robot.target_dim)
    np.testing.assert_allclose(np.array(fk.map(len(x))(x.T)).T, robot.fk(x), rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.array(fk(x[0])).ravel(), robot.fk(x[0]), rtol=0, atol=1e-12)


def test_casadi_joint_fk_and_inverse_articulation_match(robot: Robot) -> None:
    x = interior(robot, np.random.default_rng(13), 10)
    q = robot.to_joint(x)
    joint_fk = robot.casadi_joint_fk()
    np.testing.assert_allclose(np.array(joint_fk.map(len(q))(q.T)).T, robot.joint_fk(q), rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.array(joint_fk.map(len(q))(q.T)).T, robot.fk(x), rtol=0, atol=1e-12)
    qs = ca.SX.sym("q", robot.dof)
    back = ca.Function("back", [qs], [robot.articulation.casadi_to_articulatory(qs)])
    np.testing.assert_allclose(np.array(back.map(len(q))(q.T)).T, x, rtol=0, atol=1e-12)


def test_torch_matches_pinocchio(robot: Robot) -> None:
    x = interior(robot, np.random.default_rng(4), 24)
    expected = robot.fk(x)
    batched = robot.torch_fk(torch.from_numpy(x))
    assert batched.dtype == torch.float64 and batched.shape == (24, robot.target_dim)
    np.testing.assert_allclose(batched.numpy(), expected, rtol=0, atol=1e-12)
    single = robot.torch_fk(torch.from_numpy(x[0]))
    np.testing.assert_allclose(single.numpy(), expected[0], rtol=0, atol=1e-12)
    grid = robot.torch_fk(torch.from_numpy(x.reshape(4, 6, robot.dof)))
    np.testing.assert_allclose(grid.numpy().reshape(24, -1), expected, rtol=0, atol=1e-12)


def test_backends_handle_an_endpoint_fixed_to_the_world() -> None:
    arm = robots.load("planar-2link")
    robot = Robot(arm.model, ("universe", "tip"), "xy", arm.articulation)
    x = interior(robot, np.random.default_rng(11), 3)
    np.testing.assert_allclose(robot.fk(x)[:, :2], 0.0)
    np.testing.assert_allclose(robot.torch_fk(torch.from_numpy(x)).numpy(), robot.fk(x), atol=1e-12)
    casadi_y = np.array(robot.casadi_fk()(x[0])).ravel()
    np.testing.assert_allclose(casadi_y, robot.fk(x[0]), atol=1e-12)


def test_torch_keeps_float32() -> None:
    arm = robots.load("manipulator-2")
    x = torch.zeros(5, 6, dtype=torch.float32)
    y = arm.torch_fk(x)
    assert y.dtype == torch.float32
    np.testing.assert_allclose(y.numpy(), np.tile([0.4, 0, -0.4, 0], (5, 1)), atol=1e-6)


# ------------------------------------------------------------------------------------ Jacobians


def test_jacobian_matches_finite_differences(robot: Robot) -> None:
    x = interior(robot, np.random.default_rng(5))
    step = 1e-6
    columns = [(robot.fk(x + step * e) - robot.fk(x - step * e)) / (2 * step) for e in np.eye(robot.dof)]
    np.testing.assert_allclose(robot.jacobian(x), np.array(columns).T, rtol=0, atol=1e-6)


def test_jacobian_matches_autodiff(robot: Robot) -> None:
    x = interior(robot, np.random.default_rng(6), 4)
    jacobian = robot.jacobian(x)
    assert jacobian.shape == (4, robot.target_dim, robot.dof)
    symbol = ca.SX.sym("x", robot.dof)
    casadi_jacobian = ca.Function("J", [symbol], [ca.jacobian(robot.casadi_fk()(symbol), symbol)])
    for xn, jn in zip(x, jacobian):
        torch_jacobian = torch.autograd.functional.jacobian(robot.torch_fk, torch.from_numpy(xn))
        np.testing.assert_allclose(torch_jacobian.numpy(), jn, rtol=0, atol=1e-10)
        np.testing.assert_allclose(np.array(casadi_jacobian(xn)), jn, rtol=0, atol=1e-10)
        np.testing.assert_allclose(robot.jacobian(xn), jn, rtol=0, atol=0)


def test_jacobian_finite_at_asin_bounds() -> None:
    jacobian = robots.load("manipulator-1").jacobian(np.ones(6))
    assert np.all(np.isfinite(jacobian))


# ------------------------------------------------------------------------------------------ URDF


def test_urdf_round_trip(robot: Robot, tmp_path: Path) -> None:
    path = robot.to_urdf(tmp_path / "robot.urdf")
    again = robots.from_urdf(path, frames=robot.frames, coords=robot.coords, articulation=robot.articulation)
    assert again.name == robot.name
    x = interior(robot, np.random.default_rng(7), 10)
    np.testing.assert_allclose(again.fk(x), robot.fk(x), rtol=0, atol=1e-12)
    np.testing.assert_allclose(again.jacobian(x), robot.jacobian(x), rtol=0, atol=1e-12)
    np.testing.assert_allclose(again.model.lowerPositionLimit, robot.model.lowerPositionLimit)
    np.testing.assert_allclose(again.model.upperPositionLimit, robot.model.upperPositionLimit)


def test_default_articulation_spans_urdf_limits(tree: Robot) -> None:
    np.testing.assert_allclose(tree.to_joint(-np.ones(tree.dof)), tree.model.lowerPositionLimit)
    np.testing.assert_allclose(tree.to_joint(np.ones(tree.dof)), tree.model.upperPositionLimit)
    assert set(tree.model.upperPositionLimit) == {0.7, 2.0, 1.5, 0.4, 1.0}


def test_to_urdf_refuses_a_branch_order_urdf_would_change(tmp_path: Path) -> None:
    # urdfdom orders sibling joints by name, so Pinocchio would number "alpha" before "zeta".
    model = pin.Model()
    root = model.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), "root")
    for branch in ("zeta", "alpha"):
        joint = model.addJoint(root, pin.JointModelRZ(), pin.SE3.Identity(), branch)
        tip = pin.Frame(f"{branch}_tip", joint, pin.SE3.Identity(), pin.FrameType.OP_FRAME)
        model.addFrame(tip)
    robot = Robot(model, ("zeta_tip", "alpha_tip"), "xy", Articulation.asin(3), name="tree")
    with pytest.raises(RobotError, match="order.*'alpha', 'zeta'.*rename"):
        robot.to_urdf(tmp_path / "tree.urdf")
    assert not (tmp_path / "tree.urdf").exists()


# ---------------------------------------------------------------------------------------- errors


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: robots.load("arm-3"), "'arm-3'.*manipulator-1, manipulator-2, panda, planar-2link, ur5"),
        (lambda: robots.from_urdf("/no/such/arm.urdf", frames=("tip",)), "/no/such/arm.urdf"),
        (lambda: ARM.fk([0.0, 0.0, 0.0]), r"shape \(2,\).*\(3,\)"),
        (lambda: ARM.fk([[[0.0, 0.0]]]), r"shape \(2,\)"),
        (lambda: ARM.fk([0.0, np.nan]), "NaN"),
        (lambda: ARM.jacobian([np.inf, 0.0]), "NaN or inf"),
        (lambda: ARM.joint_fk([0.0, np.nan]), "q contains NaN"),
        (lambda: ARM.fk(["a", "b"]), "array of numbers"),
        (lambda: ARM.fk([1.5, 0.0]), "unit 0 is asin-coded.*1.5"),
        (lambda: ARM.torch_fk([0.0, 0.0]), "torch.Tensor"),
        (lambda: ARM.torch_fk(torch.zeros(3)), r"\(\.\.\., 2\)"),
        (lambda: Robot(ARM.model, "tip", "xw", ARM.articulation), "coords.*'xw'"),
        (lambda: Robot(ARM.model, "tip", "xy", Articulation.asin(3)), "3 units.*2 joint"),
        (lambda: Articulation(("linear", "cubic"), (1, 1), (0, 0)), "'cubic'"),
        (lambda: Articulation.linear([0.0]), "nonzero"),
        (lambda: Articulation.linear_from_limits([1.0], [0.0]), "lower < upper"),
    ],
)
def test_user_errors_name_the_problem(call: Callable[[], object], match: str) -> None:
    with pytest.raises(RobotError, match=match):
        call()


def test_unknown_frame_lists_frames(tmp_path: Path) -> None:
    with pytest.raises(RobotError, match="no frame 'hand'.*tool_a.*tool_b"):
        robots.from_urdf(write(tmp_path, "tree.urdf", TREE_URDF), frames=("tool_a", "hand"))


@pytest.mark.parametrize("axis", ["0 0 1", "0 0 -1"])  # Pinocchio's RUBZ and RevoluteUnboundedUnaligned
def test_a_continuous_joint_is_refused_with_what_to_do(tmp_path: Path, axis: str) -> None:
    text = TREE_URDF.replace('name="b_turn" type="revolute"', 'name="b_turn" type="continuous"')
    text = text.replace('<axis xyz="0 0 -1"/>', f'<axis xyz="{axis}"/>')
    with pytest.raises(RobotError, match="'b_turn' is continuous.*make it revolute with limits"):
        robots.from_urdf(write(tmp_path, "tree.urdf", text), frames=("tool_b",))


def test_a_mimic_joint_is_refused_not_freed(tmp_path: Path) -> None:
    text = TREE_URDF.replace('<axis xyz="0 0 -1"/>', '<axis xyz="0 0 -1"/> <mimic joint="b_skew" multiplier="2"/>')
    with pytest.raises(RobotError, match="'b_turn' in .* mimics joint 'b_skew'.*make it fixed, or remove"):
        robots.from_urdf(write(tmp_path, "tree.urdf", text), frames=("tool_b",))


def test_non_unit_axis_is_refused() -> None:
    model = pin.Model()
    joint = model.addJoint(0, pin.JointModelRevoluteUnaligned(np.array([1.0, 2.0, 3.0])), pin.SE3.Identity(), "skew")
    model.addFrame(pin.Frame("tip", joint, pin.SE3.Identity(), pin.FrameType.OP_FRAME))
    with pytest.raises(RobotError, match="'skew' has an axis of norm 3.74166"):
        Robot(model, ("tip",), "xyz", Articulation.asin(1))


def test_unusable_limits_ask_for_an_articulation(tmp_path: Path) -> None:
    text = TREE_URDF.replace('lower="-1" upper="2"', 'lower="0" upper="0"')
    path = write(tmp_path, "tree.urdf", text)
    with pytest.raises(RobotError, match="'a_tilt'.*pass articulation="):
        robots.from_urdf(path, frames=("tool_a",))
    robot = robots.from_urdf(path, frames=("tool_a",), articulation=Articulation.asin(5))
    assert robot.dof == 5


def test_invalid_urdf_is_a_robot_error(tmp_path: Path) -> None:
    with pytest.raises(RobotError, match="could not read"):
        robots.from_urdf(write(tmp_path, "bad.urdf", "<robot name='x'><joint/></robot>"), ("x",))
    with pytest.raises(RobotError, match="not well-formed XML"):
        robots.from_urdf(write(tmp_path, "cut.urdf", TREE_URDF[:200]), ("x",))


def test_package_import_is_light() -> None:
    code = "import sys, robots; assert not {'torch', 'casadi'} & set(sys.modules), sys.modules"
    subprocess.run([sys.executable, "-c", code], check=True, cwd=Path(__file__).parents[1])


# ---------------------------------------------------------------------------------- articulation

PAPER_ARTICULATION = robots.load("manipulator-1").articulation
MIXED = Articulation(("linear", "asin", "linear", "asin"), (0.5, 1.0, -2.0, 0.3), (0.0, 0.0, 1.0, -0.2))


@pytest.mark.parametrize("articulation", [PAPER_ARTICULATION, MIXED])
def test_articulation_round_trip(articulation: Articulation) -> None:
    x = np.random.default_rng(8).uniform(-1, 1, (50, articulation.dof))
    q = articulation.to_joint(x)
    np.testing.assert_allclose(articulation.to_articulatory(q), x, rtol=0, atol=1e-12)
    np.testing.assert_allclose(articulation.to_joint(x[0]), articulation.to_joint(x)[0])


@pytest.mark.parametrize("articulation", [PAPER_ARTICULATION, MIXED])
def test_dq_dx_matches_finite_differences(articulation: Articulation) -> None:
    x = np.random.default_rng(9).uniform(-0.95, 0.95, (10, articulation.dof))
    step = 1e-6
    numeric = (articulation.to_joint(x + step) - articulation.to_joint(x - step)) / (2 * step)
    np.testing.assert_allclose(articulation.dq_dx(x), numeric, rtol=0, atol=1e-6)
    assert np.all(np.isfinite(articulation.dq_dx(np.ones(articulation.dof))))


@pytest.mark.parametrize("articulation", [PAPER_ARTICULATION, MIXED])
def test_symbolic_articulations_match_numpy(articulation: Articulation) -> None:
    x = np.random.default_rng(10).uniform(-1, 1, (6, articulation.dof))
    np.testing.assert_allclose(
        articulation.torch_to_joint(torch.from_numpy(x)).numpy(), articulation.to_joint(x), rtol=0, atol=1e-15
    )
    symbol = ca.SX.sym("x", articulation.dof)
    function = ca.Function("q", [symbol], [articulation.casadi_to_joint(symbol)])
    np.testing.assert_allclose(np.array(function(x[0])).ravel(), articulation.to_joint(x[0]), rtol=0, atol=1e-15)


def test_paper_articulation_and_limits() -> None:
    assert PAPER_ARTICULATION == Articulation.concatenate(Articulation.linear([0.5, 0.5]), Articulation.asin(4))
    lower, upper = MIXED.joint_limits(-np.ones(4), np.ones(4))
    np.testing.assert_allclose(lower, [-0.5, -np.pi / 2, -1.0, -0.2 - 0.3 * np.pi / 2])
    np.testing.assert_allclose(upper, [0.5, np.pi / 2, 3.0, -0.2 + 0.3 * np.pi / 2])
    limits = Articulation.linear_from_limits([-0.5, 0.0], [0.7, 0.4])
    np.testing.assert_allclose(limits.to_joint([[-1, -1], [1, 1]]), [[-0.5, 0.0], [0.7, 0.4]])
    # An optimiser's relaxed bound (IPOPT's default relaxation is 1e-8) is clipped, not refused.
    np.testing.assert_allclose(Articulation.asin(1).to_joint([1 + 1e-8]), [np.pi / 2])


@pytest.mark.parametrize("name", ["manipulator-1", "panda"])
def test_a_batch_evaluates_each_distinct_posture_once_to_the_bits_of_one_by_one(name, monkeypatch):
    robot = robots.load(name)
    x = np.random.default_rng(3).uniform(robot.lower, robot.upper, (12, robot.dof))
    batch = np.concatenate([x, x[2:9], x[:1], -0.0 * x[:1] + x[:1]])  # 21 rows, 12 distinct
    one_by_one = np.stack([robot.fk(row) for row in batch])
    calls = []
    evaluate = robot._kinematics
    monkeypatch.setattr(robot, "_kinematics", lambda q, *rest: calls.append(q) or evaluate(q, *rest))
    assert np.array_equal(robot.fk(batch), one_by_one)
    assert len(calls) == 12
