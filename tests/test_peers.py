"""The peer methods (optional extra ``peers``): registered exactly when their libraries import,
their ETS chains equal to the Robot's kinematics, and a clear failure on tasks they cannot
express. The conformance suite runs them on every standard task when they are registered."""

from __future__ import annotations

import importlib.util

import numpy as np
import pytest

from methods import peers
from workbench import available, load_task, make, run
from workbench.errors import PluginError
from workbench.interface.registry import unavailable
from workbench.model.constraints import TargetConstraint
from workbench.model.task import Sequence, Task


def test_registered_exactly_when_installed():
    """A peer whose libraries are missing is left out quietly, its reason the extra to install."""
    for name, modules in peers.REQUIREMENTS.items():
        installed = all(importlib.util.find_spec(module) for module in modules)
        assert (name in available()) == installed
        assert (name in unavailable()) == (not installed)
        if not installed:
            assert unavailable()[name].endswith("pip install -e '.[peers]'")
            with pytest.raises(PluginError, match=f"method {name!r} is not available here: {name} needs"):
                make(name)


def test_rtb_chains_match_robot_kinematics():
    pytest.importorskip("roboticstoolbox", reason=unavailable().get("rtb-lm", "rtb-lm is not installed"))
    from methods.peers.rtb_ik import chains

    rng = np.random.default_rng(0)
    for task_name in ("cyclic-square", "two-arm", "planar-2link-arc"):
        robot = load_task(task_name).plant
        for x in rng.uniform(-1, 1, (20, robot.dof)):
            q, y = robot.to_joint(x), robot.fk(x)
            for chain, rows in zip(chains(robot), robot.endpoints):
                tip = chain.ets.fkine(q[list(chain.indices)]).t
                np.testing.assert_allclose(tip[:2], y[list(rows)], atol=1e-12)


@pytest.mark.parametrize("name, module", [("pink", "pink"), ("rtb-lm", "roboticstoolbox")])
def test_unsupported_tasks_fail_with_a_reason(name, module):
    pytest.importorskip(module, reason=unavailable().get(name, f"{name} is not installed"))
    plant = load_task("cyclic-square").plant
    step = TargetConstraint.build([0.3, 0.1], kinds=["eq", "ge"])
    task = Task("mixed", plant, (Sequence("s", (step,)),))
    row = run(make(name), task, seed=0).row()
    assert row["status"] == "failed" and "every component eq" in row["message"]
    linear = run(make(name), load_task("toy-linear"), seed=0).row()
    assert linear["status"] == "failed" and "Pinocchio plants only" in linear["message"]


@pytest.mark.parametrize("name, module", [("pink", "pink"), ("rtb-lm", "roboticstoolbox")])
def test_postures_stay_within_the_joint_limits(name, module):
    """Random reachable targets from the centre: every returned posture within the bounds."""
    pytest.importorskip(module, reason=unavailable().get(name, f"{name} is not installed"))
    plant = load_task("cyclic-square").plant
    rng = np.random.default_rng(1)
    targets = plant.fk(rng.uniform(-1, 1, (10, plant.dof)))
    steps = tuple(TargetConstraint.build(y) for y in targets)
    task = Task("random", plant, (Sequence("s", steps),))
    result = run(make(name), task, seed=0)
    assert result.row()["status"] == "satisfied", result.row()["message"]
    assert np.all(np.abs(result.solution.x[0]) <= 1.0)
