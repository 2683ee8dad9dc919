"""The public API (docs/api.md): ``workbench.solve`` gives the row ``run`` gives, from a task's
name, its file or the Task itself; ``import workbench`` stays light; every public name resolves
and is documented."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import pytest

import workbench
from workbench.errors import WorkbenchError
from workbench.interface.registry import make
from workbench.model.standard_tasks import load_task
from workbench.running.runner import run
from workbench.store.columns import TIME_COLUMNS

ROOT = Path(__file__).resolve().parents[1]
TASK_FILE = ROOT / "workbench" / "model" / "tasks" / "cyclic-square.toml"


def _untimed(row: dict) -> dict:
    """A row without its timing columns, NaN made comparable."""
    return {
        key: ("nan" if isinstance(value, float) and math.isnan(value) else value)
        for key, value in row.items()
        if key not in TIME_COLUMNS
    }


@pytest.fixture(scope="module")
def run_row() -> dict:
    return _untimed(run(make("pseudoinverse"), load_task("cyclic-square"), 0).row())


def test_solve_by_name_gives_the_run_row(run_row):
    result = workbench.solve("cyclic-square", "pseudoinverse", seed=0)
    assert isinstance(result, workbench.Result)
    assert _untimed(result.row()) == run_row


@pytest.mark.parametrize("task", [TASK_FILE, str(TASK_FILE), load_task("cyclic-square")], ids=["path", "str", "task"])
def test_solve_by_file_or_task_gives_the_same_row(task, run_row):
    assert _untimed(workbench.solve(task, "pseudoinverse").row()) == run_row


def test_solve_takes_a_method_instance(run_row):
    assert _untimed(workbench.solve("cyclic-square", make("pseudoinverse")).row()) == run_row


def test_solve_passes_parameters_to_make():
    solved = workbench.solve("cyclic-square", "pseudoinverse", seed=1, max_iterations=3).row()
    ran = run(make("pseudoinverse", max_iterations=3), load_task("cyclic-square"), 1).row()
    assert solved["params"] == ran["params"] and '"max_iterations": 3' in solved["params"]
    assert _untimed(solved) == _untimed(ran)


def test_solve_refuses_parameters_with_an_instance_and_bad_arguments():
    with pytest.raises(WorkbenchError, match="Method instance"):
        workbench.solve("cyclic-square", make("pseudoinverse"), max_iterations=3)
    with pytest.raises(WorkbenchError, match="method must be"):
        workbench.solve("cyclic-square", 3)
    with pytest.raises(WorkbenchError, match="task must be"):
        workbench.solve(3, "pseudoinverse")
    with pytest.raises(WorkbenchError):
        workbench.solve("no-such-task", "pseudoinverse")
    with pytest.raises(WorkbenchError):
        workbench.solve("cyclic-square", "no-such-method")


def test_every_public_name_resolves_and_nothing_else():
    assert sorted(workbench.__all__) == sorted(workbench._HOMES)
    for name in workbench.__all__:
        assert getattr(workbench, name) is not None
    assert set(workbench.__all__) <= set(dir(workbench))
    with pytest.raises(AttributeError):
        workbench.no_such_name  # noqa: B018


def test_import_workbench_is_light():
    heavy = "('numpy', 'torch', 'casadi', 'pinocchio')"
    code = f"import sys, workbench; print(sorted(m for m in {heavy} if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT)
    assert out.stdout.strip() == "[]"


def test_docs_api_lists_every_public_name():
    text = (ROOT / "docs" / "api.md").read_text(encoding="utf-8")
    missing = [name for name in workbench.__all__ if f"`{name}" not in text]
    assert not missing, f"docs/api.md does not list {missing}"
