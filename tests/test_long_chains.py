"""Plants of many joints (issue 32, item 2): building a plant stays linear in its joints, and a
plant above :data:`robots.kinematics.MAX_JOINTS` is refused in one line.

Pinocchio's ``Data`` allocates four nv x nv x nv tensors (32 nv^3 bytes: 0.5 GB at 200 joints,
32 GB at 1000), so a robot above :data:`robots.robot.PINOCCHIO_JOINTS` never builds one: its
kinematics come from the compiled model, held here to Pinocchio's. The chains are those of
``benchmarks/long_chains.py`` (1 mm links, revolute about z); the growth is checked by counts
(CasADi instructions, Python allocations while building), never by time or RSS.
"""

from __future__ import annotations

import tracemalloc
from pathlib import Path

import numpy as np
import pytest

import robots
import robots.kinematics
import robots.robot
from benchmarks.long_chains import LINK, write_chain
from robots import RobotError
from workbench.interface.registry import make
from workbench.model.plants import capabilities, check_capabilities
from workbench.model.taskfile import load_task_file
from workbench.running.runner import run

LINKS = 100
"""A chain above PINOCCHIO_JOINTS (whose Data would take 32 MB), cheap to build and solve."""


def test_a_long_chain_loads_and_solves_without_pinocchio_data(tmp_path: Path) -> None:
    _, task_file = write_chain(tmp_path, LINKS)
    task = load_task_file(task_file)
    robot = task.plant
    assert robot.dof == LINKS and not robot.uses_pinocchio
    np.testing.assert_allclose(robot.fk(np.zeros(LINKS)), [LINKS * LINK, 0.0], atol=1e-15)
    result = run(make("pseudoinverse"), task, 0)
    assert result.row()["status"] == "satisfied"
    robot.jacobian(np.zeros(LINKS)), robot.link_points(np.zeros(LINKS)), robot.casadi_fk()
    assert "_data" not in vars(robot)  # no call made Pinocchio's Data
    assert capabilities(robot).pinocchio is None  # the peers would build one


@pytest.mark.parametrize(
    ("name", "coords"), [("panda", "x y z Zz Xy"), ("ur5", "xyz"), ("manipulator-2", None), ("planar-2link", None)]
)
def test_the_compiled_models_kinematics_are_pinocchios(monkeypatch, name: str, coords: str | None) -> None:
    pinocchio = robots.load(name, coords)
    monkeypatch.setattr(robots.robot, "PINOCCHIO_JOINTS", 0)
    compiled = robots.load(name, coords)
    assert pinocchio.uses_pinocchio and not compiled.uses_pinocchio
    x = np.random.default_rng(3).uniform(-1, 1, (8, compiled.dof))
    np.testing.assert_allclose(compiled.fk(x), pinocchio.fk(x), rtol=0, atol=1e-14)
    np.testing.assert_allclose(compiled.jacobian(x), pinocchio.jacobian(x), rtol=0, atol=1e-13)
    check_capabilities(compiled)  # fk_jacobian bit for bit, batch_fk, compiled, link_points, CasADi


def test_building_a_chain_grows_linearly_with_its_links(tmp_path: Path) -> None:
    """Four times the links, about four times the CasADi instructions and at most four times the
    Python allocations of building the robot (3.2 today; a quadratic step would give up to 16)."""

    def built(links: int) -> tuple[int, int]:
        urdf, _ = write_chain(tmp_path, links)
        tracemalloc.start()
        robot = robots.from_urdf(urdf, "tip", "xy")
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        return robot.casadi_fk().n_instructions(), peak

    (small_ops, small_bytes), (large_ops, large_bytes) = built(100), built(400)
    assert 3.6 < large_ops / small_ops < 4.4
    assert large_bytes / small_bytes < 4.0


def test_a_urdf_above_the_limit_is_refused_in_one_line_before_pinocchio_reads_it(
    tmp_path: Path, monkeypatch, workbench_main
) -> None:
    monkeypatch.setattr(robots.kinematics, "MAX_JOINTS", 40)  # the limit's check, on a small file
    _, task_file = write_chain(tmp_path, 40)  # with the tip's fixed joint, one joint too many
    monkeypatch.setattr("pinocchio.buildModelFromUrdf", lambda path: pytest.fail("Pinocchio read the URDF"))
    ran = workbench_main("solve", str(task_file), "pseudoinverse")
    assert ran.returncode == 2 and ran.stdout == ""
    (line,) = ran.stderr.splitlines()
    assert line.endswith("chain-40.urdf (fixed joints included) has 41 joints; a plant may have at most 40.")


def test_a_model_built_in_code_above_the_limit_is_refused(monkeypatch) -> None:
    monkeypatch.setattr(robots.kinematics, "MAX_JOINTS", 5)
    with pytest.raises(RobotError, match=r"^the model 'manipulator-1' has 6 joints; a plant may have at most 5\.$"):
        robots.load("manipulator-1")
