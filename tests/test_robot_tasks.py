"""The robot tasks (docs/tasks.md, "The robot tasks"): they load by name, ship with the package, stay
out of the standard tasks, and a per-step method satisfies each; the study that runs them."""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest

from methods.sequential_network.params import LEARNED_MODEL, PLANAR_BASE, ROBOT_BASE
from workbench import make, run
from workbench.errors import WorkbenchError
from workbench.model.standard_tasks import load_task, robot_task_names, standard_task_names
from workbench.running.catalogue import load_study
from workbench.running.study import MethodSpec, Study
from workbench.running.study_runner import select_methods

ROOT = Path(__file__).resolve().parents[1]
ROBOT = {
    # name: (plant, its components, steps, rows constrained per step, tolerance (metres, and unit-vector
    # components for an axis))
    "panda-circle": ("panda", ("x", "y", "z", "Zz"), 16, [4] * 16, 0.01),
    "panda-pick-place": ("panda", ("x", "y", "z"), 4, [3, 2, 3, 2], 0.002),
    "ur5-square": ("ur5", ("x", "y", "z"), 4, [3] * 4, 0.01),
}


def test_the_robot_tasks_are_registered_apart_from_the_standard_ones():
    assert robot_task_names() == sorted(ROBOT)
    assert standard_task_names() == [
        "cyclic-square",
        "cyclic-square-cw",
        "four-squares",
        "line-a",
        "line-b",
        "planar-2link-arc",
        "shifted-square",
        "toy-linear",
        "two-arm",
    ]


def test_the_package_data_ships_the_robot_tasks():
    data = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["package-data"]
    shipped = {p.name for g in data["workbench.model"] for p in (ROOT / "workbench" / "model").glob(g)}
    assert {f"{name}.toml" for name in ROBOT} <= shipped


@pytest.mark.parametrize("name", sorted(ROBOT))
def test_a_robot_task_loads_with_its_redundancy_stated(name):
    task = load_task(name)
    plant, components, steps, rows, tolerance = ROBOT[name]
    assert (task.plant.name, task.plant.components) == (plant, components)
    (sequence,) = task.sequences
    assert (len(sequence), sequence.cyclic, task.tolerance) == (steps, True, tolerance)
    assert [sum(kind != "free" for kind in step.kinds) for step in sequence.steps] == rows
    redundancies = sorted({task.plant.dof - min(r, 3) for r in rows})  # an inequality binds or not
    assert all(f"{r}" in task.description for r in redundancies) and "redundancy" in task.description


@pytest.mark.parametrize("name", sorted(ROBOT))
def test_pseudoinverse_from_the_centre_satisfies_each_robot_task(name):
    row = run(make("pseudoinverse"), load_task(name), seed=0).metrics
    assert row.status == "satisfied", (row.max_error, row.message)


def test_compare_robots_runs_every_method_with_its_overrides():
    study = load_study("compare-robots")
    assert study.tasks == tuple(sorted(ROBOT))
    specs = {spec.name: spec for spec in select_methods(study, None)}
    assert specs["jacobian-transpose"] == MethodSpec("jacobian-transpose", {"alpha": 0.1}, "jacobian-transpose")
    assert specs["pseudoinverse"] == MethodSpec("pseudoinverse")
    assert specs["sequential-network"].params["model_trials"] == 20000  # the paper's frozen model
    assert specs["sequential-network[robot-base+learned-model]"].params == dict(ROBOT_BASE, **LEARNED_MODEL)


def test_compare_runs_the_learner_twice_its_frozen_model_and_its_model_learned_on_its_experience():
    specs = {spec.name: spec for spec in select_methods(load_study("compare"), None)}
    assert specs["sequential-network"] == MethodSpec("sequential-network")
    assert specs["sequential-network[planar-base+learned-model]"].params == dict(PLANAR_BASE, **LEARNED_MODEL)


def test_a_study_with_methods_and_overrides_is_refused():
    with pytest.raises(WorkbenchError, match="overrides are for a study that lists no methods"):
        Study("s", "d", ("cyclic-square",), methods=(MethodSpec("trajopt"),), overrides={"trajopt": {"starts": 2}})
