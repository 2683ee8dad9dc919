"""Robots by name from example-robot-data (robots/example_robots.py), and the cross-check of the
repository's own Panda and UR5 descriptions against that package's.

The cross-check needs the optional extra (``pip install -e '.[robots]'``) and is skipped
without it; CI runs it only where the extra is installed. The tests of what a user sees without
the extra (one line saying how to install it) always run.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import robots
from robots import example_robots
from workbench.model.taskfile import task_from_dict

INSTALLED = example_robots.version() is not None
needs_extra = pytest.mark.skipif(not INSTALLED, reason=f"example-robot-data is not installed: {example_robots.INSTALL}")

POSTURES = 200
TOLERANCE = 1e-9  # metres for positions; the same for the rotation matrices' entries


def frame_poses(robot: robots.Robot, qs: np.ndarray) -> list[pin.SE3]:
    """The endpoint frame's pose in the root link at each joint vector of ``qs``."""
    model = robot.model
    data, frame = model.createData(), model.getFrameId(robot.frames[0])
    poses = []
    for q in qs:
        pin.framesForwardKinematics(model, data, q)
        poses.append(pin.SE3(data.oMf[frame]))
    return poses


def joint_names(robot: robots.Robot) -> list[str]:
    return [robot.model.names[i] for i in range(1, robot.model.njoints)]


@needs_extra
@pytest.mark.parametrize("name", ["panda", "ur5"])
def test_the_repositorys_flange_poses_are_example_robot_datas_on_random_postures(name):
    """``panda_link8`` and ``tool0`` of robots/descriptions/ against example-robot-data's
    panda.urdf and ur5_robot.urdf, on 200 joint vectors drawn within both descriptions' limits."""
    ours, theirs = robots.load(name), robots.load(f"erd:{name}")
    assert ours.frames == theirs.frames and joint_names(ours) == joint_names(theirs)
    lower = np.maximum(ours.model.lowerPositionLimit, theirs.model.lowerPositionLimit)
    upper = np.minimum(ours.model.upperPositionLimit, theirs.model.upperPositionLimit)
    qs = np.random.default_rng(33).uniform(lower, upper, size=(POSTURES, ours.model.nq))
    for q, a, b in zip(qs, frame_poses(ours, qs), frame_poses(theirs, qs)):
        np.testing.assert_allclose(a.translation, b.translation, rtol=0, atol=TOLERANCE, err_msg=f"q = {q}")
        np.testing.assert_allclose(a.rotation, b.rotation, rtol=0, atol=TOLERANCE, err_msg=f"q = {q}")


@needs_extra
def test_the_descriptions_limits_differ_only_at_the_ur5_elbow():
    """What the cross-check found besides the poses (docs/tasks.md, "Robots by name from
    example-robot-data"): the Panda's limits are example-robot-data's; the UR5's too but the
    elbow's, +-2 pi here and +-pi there."""
    for name, differ in (("panda", []), ("ur5", ["elbow_joint"])):
        ours, theirs = robots.load(name).model, robots.load(f"erd:{name}").model
        found = [
            joint
            for joint, a, b, c, d in zip(
                joint_names(robots.load(name)),
                ours.lowerPositionLimit,
                theirs.lowerPositionLimit,
                ours.upperPositionLimit,
                theirs.upperPositionLimit,
            )
            if abs(a - b) > 1e-9 or abs(c - d) > 1e-9
        ]
        assert found == differ, name
    elbow = joint_names(robots.load("ur5")).index("elbow_joint")
    assert robots.load("ur5").model.upperPositionLimit[elbow] == pytest.approx(2 * np.pi)
    assert robots.load("erd:ur5").model.upperPositionLimit[elbow] == pytest.approx(np.pi, abs=1e-9)


@needs_extra
@pytest.mark.parametrize("name", example_robots.names())
def test_every_catalogued_arm_loads_as_a_plant_in_metres(name):
    robot = robots.load(name)
    assert robot.name == name and robot.frames == (example_robots.ARMS[name.removeprefix("erd:")].frame,)
    x = np.random.default_rng(0).uniform(-1, 1, size=robot.dof)
    y, jacobian = robot.fk(x), robot.jacobian(x)
    assert y.shape == (3,) and np.all(np.isfinite(y)) and np.linalg.norm(y) < 2.0  # metres: within reach
    assert jacobian.shape == (3, robot.dof) and np.all(np.isfinite(jacobian))
    assert not set(example_robots.ARMS[name.removeprefix("erd:")].held) & set(joint_names(robot))


@needs_extra
def test_a_task_file_names_an_example_robot_data_arm(workbench_main, tmp_path):
    task = task_from_dict(
        {"name": "erd-line", "plant": "erd:panda", "sequences": [{"targets": [[0.5, 0.0, 0.4], [0.5, 0.1, 0.4]]}]}
    )
    assert task.plant.name == "erd:panda" and task.plant.dof == 7
    listed = workbench_main("robots")
    assert listed.returncode == 0 and listed.stderr == ""
    for name in example_robots.names():
        assert any(line.split()[:3] == [name, str(robots.load(name).dof), "DOF"] for line in listed.stdout.splitlines())


@pytest.fixture
def without_the_extra(monkeypatch):
    """example-robot-data as if it were not installed."""
    monkeypatch.setattr(example_robots, "version", lambda: None)
    example_robots.folder.cache_clear()
    yield
    example_robots.folder.cache_clear()


def test_without_the_extra_a_name_says_how_to_install_it(without_the_extra, workbench_main):
    with pytest.raises(robots.RobotError, match=r"need the package example-robot-data: pip install -e '\.\[robots\]'"):
        robots.load("erd:panda")
    with pytest.raises(Exception, match=r"plant: the example-robot-data robots need .*\[robots\]"):
        task_from_dict({"name": "t", "plant": "erd:ur5", "sequences": [{"targets": [[0.5, 0.0, 0.4]]}]})
    listed = workbench_main("robots")
    assert listed.returncode == 0
    lines = listed.stdout.splitlines()
    assert sum("example-robot-data" in line for line in lines) == 1 and "pip install -e '.[robots]'" in lines[-1]
    assert all(line.split()[0] in robots.available() for line in lines[1:-1])


def test_a_mistyped_name_suggests_the_closest():
    with pytest.raises(robots.RobotError, match=r"no robot 'erd:pnda' \(did you mean 'erd:panda'\?\)"):
        robots.load("erd:pnda")
    assert robots.load("panda").name == "panda"  # a plain name is the repository's own, extra or not
