"""The "Add a method" example (docs/adding-a-method.md), run as the guide says (the commands
in-process), so that the guide cannot rot."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from workbench import standard_task_names
from workbench.interface import registry
from workbench.testing import CHECKS

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "damped_least_squares.py"


def test_example_runs_through_workbench_solve(workbench_main):
    out = workbench_main(
        "--load", str(EXAMPLE), "solve", "cyclic-square", "damped-least-squares", "--set", "damping=0.02", "--json"
    )
    assert out.returncode == 0, out.stderr
    payload = json.loads(out.stdout)
    assert payload["method"] == "damped-least-squares" and payload["status"] == "satisfied"
    assert payload["params"] == {"damping": 0.02, "iterations": 200}


SLOW_TASKS = {"cyclic-square-cw", "four-squares", "cyclic-square", "shifted-square", "two-arm"}
"""Its checks on these tasks are marked ``slow`` (their 200-iteration solves, about 10 s of the
module's 15 on two quiet cores); every check runs by default on the others."""


@pytest.mark.parametrize(
    "task", [pytest.param(t, marks=[pytest.mark.slow] if t in SLOW_TASKS else []) for t in standard_task_names()]
)
@pytest.mark.parametrize("check", CHECKS, ids=lambda c: c.__name__)
def test_example_passes_the_conformance_checks(isolated_registry, check, task):
    registry.load_plugin(str(EXAMPLE))
    check("damped-least-squares", task)


def test_workbench_check_prints_the_conformance_table(workbench_main):
    out = workbench_main("check", "damped-least-squares", "--load", str(EXAMPLE), "--tasks", "line-a,toy-linear")
    assert out.returncode == 0, out.stdout + out.stderr
    lines = out.stdout.splitlines()
    assert lines[0].split() == [
        "task",
        "meets_constraints",
        "within_bounds",
        "deterministic",
        "solving_again",
        "history",
        "clock",
    ]
    assert lines[1].split() == ["line-a"] + ["pass"] * 6 and lines[2].split() == ["toy-linear"] + ["pass"] * 6
    assert lines[-1] == "damped-least-squares: 12 passed, 0 failed"


def test_workbench_check_fails_a_method_that_misses_its_targets(workbench_main):
    failing = workbench_main("--load", "study_methods", "check", "test-center", "--tasks", "line-a")
    assert failing.returncode == 1, failing.stdout + failing.stderr
    assert "FAIL check_meets_constraints[line-a]: test-center on line-a: not_satisfied" in failing.stdout
    assert failing.stdout.splitlines()[-1].endswith("5 passed, 1 failed")


def test_example_fills_every_column(isolated_registry):
    """The guide's method, with its ``repeat``, gets every numeric column, ``drift`` included; only
    the columns that are empty for any plain run (no study, no known failure, no message, no task
    hash: a study's store stamps it) are."""
    import math

    import workbench

    registry.load_plugin(str(EXAMPLE))
    row = workbench.solve("cyclic-square", "damped-least-squares", drift=True).row()
    empty = {k for k, v in row.items() if v in ("", None) or (isinstance(v, float) and math.isnan(v))}
    assert empty == {"study", "known_failure", "message", "task_hash"}
    assert row["drift"] >= 0 and row["repeat_s"] > 0
    plain = workbench.solve("cyclic-square", "damped-least-squares").row()  # drift is the studies' to ask for
    assert math.isnan(plain["drift"]) and math.isnan(plain["repeat_s"])
