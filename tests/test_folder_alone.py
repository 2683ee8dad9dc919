"""Reports from the folder alone: a study folder, copied elsewhere with no task file loadable,
gives the same summary.md and figures (its tasks.json holds what they need of each task)."""

from __future__ import annotations

import shutil
from functools import partial

import pytest

import workbench.model.standard_tasks
import workbench.model.taskfile
from workbench.reports.summary import write_reports
from workbench.running.study import MethodSpec, Study
from workbench.running.study_runner import run_study
from workbench.store.task_records import TASKS

pytestmark = pytest.mark.slow  # about 15 s quiet, most of it the figures; test_study.py rebuilds a folder's too

TINY = Study(
    name="tiny",
    description="one drawn task, one linear, one method",
    tasks=("line-a", "toy-linear"),
    methods=(MethodSpec("pseudoinverse"),),
    seeds=2,
)


def _outputs(folder) -> dict[str, bytes]:
    files = [folder / "summary.md", *sorted((folder / "figures").rglob("*.png"))]
    return {path.relative_to(folder).as_posix(): path.read_bytes() for path in files}


def _no_task_files(monkeypatch) -> None:
    def refuse(*args, **kwargs):
        raise AssertionError("a report loaded a task file")

    monkeypatch.setattr(workbench.model.taskfile, "load_task_file", refuse)
    monkeypatch.setattr(workbench.model.standard_tasks, "load_task_file", refuse)
    monkeypatch.setattr(workbench.model.standard_tasks, "load_task", refuse)
    monkeypatch.setattr(workbench.model.standard_tasks, "_task_folder", refuse)


@pytest.fixture(scope="module")
def original(tmp_path_factory):
    folder = tmp_path_factory.mktemp("original") / "tiny"
    run_study(TINY, folder, quiet=True, reports=partial(write_reports, figures=TINY.figures))
    return folder


def test_a_copied_folder_reports_the_same_bytes_with_no_task_file(original, tmp_path, monkeypatch, workbench_main):
    before = _outputs(original)
    assert any(name.startswith("figures/postures/") for name in before)
    copy = tmp_path / "elsewhere" / "tiny"
    shutil.copytree(original, copy)
    (copy / "summary.md").unlink()
    shutil.rmtree(copy / "figures")
    _no_task_files(monkeypatch)
    for command in ("report", "plot"):
        ran = workbench_main(command, str(copy))
        assert ran.returncode == 0, ran.stderr
    assert _outputs(copy) == before


def test_a_folder_without_tasks_json_says_to_run_again(original, tmp_path, workbench_main):
    copy = tmp_path / "old"
    shutil.copytree(original, copy)
    (copy / TASKS).unlink()
    for command in ("report", "plot"):
        ran = workbench_main(command, str(copy))
        assert ran.returncode == 2
        assert ran.stderr.count("\n") == 1 and "run its study into it again" in ran.stderr
