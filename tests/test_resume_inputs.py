"""A resume never mixes rows of different inputs or code (issue 32, item 8): a task file edited,
or a method's ``version`` bumped, between a run and its resume is refused in one line, or with
``--recompute-changed`` exactly those rows are computed again and every other row kept.

The studies are tiny (``pseudoinverse`` on ``toy-linear`` and a task file of the test's own, 2
seeds) and their cells are computed in this process (:class:`InProcessPool`, the pool's
``compute`` without a worker process), so that each test takes a fraction of a second; the
local pool itself is tested in test_pool.py and test_store.py.
"""

from __future__ import annotations

import contextlib
import shutil
import sqlite3
from pathlib import Path

import pandas as pd
import pytest

from workbench.cli import main
from workbench.errors import WorkbenchError
from workbench.interface.registry import get, register
from workbench.running import study_runner
from workbench.running.catalogue import load_study
from workbench.running.pool import compute
from workbench.running.study import MethodSpec, Study
from workbench.running.study_runner import run_study
from workbench.store.columns import IDENTITY_COLUMNS
from workbench.store.inputs import task_hash
from workbench.store.provenance import code_identity
from workbench.store.results_io import DATABASE, TABLES, read_table
from workbench.store.task_records import read_task_records

TASK = """\
name = "mine"
plant = {{ linear = [[1, 1, 0], [0, 1, 1]], lower = 0.0, upper = 1.0 }}
tolerance = {tolerance}

[[sequences]]
name = "one"
targets = [[1.0, "*"], ["*", {target}]]
"""


class InProcessPool:
    """What a study needs of the local pool, each work item computed in this process."""

    def __init__(self, *args, **kwargs) -> None:
        pass

    def __enter__(self) -> InProcessPool:
        return self

    def __exit__(self, *exc_info) -> None:
        pass

    def run(self, items):
        for item in items:
            yield from compute(item)


@pytest.fixture
def in_process(monkeypatch):
    monkeypatch.setattr(study_runner, "LocalPool", InProcessPool)


def write_task(folder: Path, target: float = 0.5, tolerance: float = 0.01) -> Path:
    path = folder / "mine.toml"
    path.write_text(TASK.format(target=target, tolerance=tolerance))
    return path


def tiny(task: Path, *methods: str) -> Study:
    return Study(
        "tiny",
        "two tasks, 2 seeds",
        tasks=("toy-linear", str(task)),
        seeds=2,
        methods=tuple(MethodSpec(m) for m in methods or ("pseudoinverse",)),
    )


def rows(folder: Path, table: str = "results.csv") -> pd.DataFrame:
    return read_table(folder, table)


def of(frame: pd.DataFrame, task: str) -> pd.DataFrame:
    """The rows of ``task``, numbered from 0."""
    return frame[frame["task"] == task].reset_index(drop=True)


def test_a_task_file_edited_before_its_resume_is_refused_in_one_line(in_process, tmp_path, capsys):
    task = write_task(tmp_path)
    out = tmp_path / "out"
    words = ["run", "compare", "--tasks", f"toy-linear,{task}", "--methods", "pseudoinverse", "--seeds", "2"]
    run_study(
        load_study("compare"), out, quiet=True, tasks=["toy-linear", str(task)], methods=["pseudoinverse"], seeds=2
    )
    before = rows(out)
    write_task(tmp_path, target=0.6)
    status = main([*words, "--out", str(out), "--quiet"])
    err = capsys.readouterr().err
    assert status == 2 and err.count("\n") == 1, err
    assert err == (
        f"workbench: error: {out} holds 2 rows computed from other inputs than this run's: task 'mine' changed "
        "since (2 rows); rerun with --recompute-changed to discard and compute exactly those rows again (the other "
        "2 rows are kept), or into another --out\n"
    )
    pd.testing.assert_frame_equal(rows(out), before)  # nothing written


def test_with_the_option_exactly_the_edited_tasks_rows_are_computed_again(in_process, tmp_path, capsys):
    task = write_task(tmp_path)
    out = tmp_path / "out"
    run_study(tiny(task), out, quiet=True)
    before = {name: rows(out, f"{name}.csv") for name in TABLES}
    tasks = read_task_records(out)
    write_task(tmp_path, target=0.6, tolerance=0.02)
    with pytest.raises(WorkbenchError, match=r"task '.*mine.toml' changed since \(2 rows\)"):
        run_study(tiny(task), out, quiet=True)
    capsys.readouterr()
    done = run_study(tiny(task), out, quiet=True, recompute_changed=True)
    assert (done.total, done.computed, done.skipped) == (4, 2, 2)
    assert capsys.readouterr().err == (
        f"workbench: {out}: computing 2 rows again (task {str(task)!r} changed since (2 rows)); "
        "the other 2 rows are kept\n"
    )
    after = {name: rows(out, f"{name}.csv") for name in TABLES}
    for name, frame in after.items():
        pd.testing.assert_frame_equal(
            of(frame, "toy-linear"), of(before[name], "toy-linear"), obj=name
        )  # kept as they were
        assert not frame.duplicated(list(TABLES[name][1])).any()
        assert len(of(frame, str(task))) == len(of(before[name], str(task)))  # replaced, not added
    assert set(of(after["results"], str(task))["task_hash"]) == {task_hash(task)}
    assert set(of(before["results"], str(task))["task_hash"]) != {task_hash(task)}
    assert not of(after["trajectories"], str(task))["x"].equals(of(before["trajectories"], str(task))["x"])
    assert read_task_records(out)[str(task)].tolerance == 0.02 != tasks[str(task)].tolerance  # its record anew
    assert run_study(tiny(task), out, quiet=True).computed == 0  # the folder now agrees with its inputs


def versioned_method() -> type:
    """A copy of ``pseudoinverse`` registered as ``test-versioned`` (the registry is the test's)."""
    return register("test-versioned")(type("Versioned", (get("pseudoinverse"),), {"__doc__": "A versioned copy."}))


def test_a_bumped_method_version_is_refused_and_recomputed_alone(in_process, isolated_registry, tmp_path, capsys):
    versioned = versioned_method()
    task = write_task(tmp_path)
    out = tmp_path / "out"
    study = tiny(task, "pseudoinverse", "test-versioned")
    run_study(study, out, quiet=True)
    before = rows(out)
    assert set(before["method_version"]) == {"1"}
    versioned.version = "2"
    with pytest.raises(WorkbenchError) as refused:
        run_study(study, out, quiet=True)
    assert "4 rows computed from other inputs" in str(refused.value)
    assert "method 'test-versioned' is at version 2, its rows at 1 (4 rows)" in str(refused.value)
    done = run_study(study, out, quiet=True, recompute_changed=True)
    assert (done.total, done.computed, done.skipped) == (8, 4, 4)
    after = rows(out)
    mine = after["method"] == "test-versioned"
    assert set(after[mine]["method_version"]) == {"2"}
    pd.testing.assert_frame_equal(
        after[~mine].reset_index(drop=True), before[before["method"] == "pseudoinverse"].reset_index(drop=True)
    )
    assert get("test-versioned").version == "2"


def test_both_causes_and_the_count_of_rows_that_differ_both_ways(in_process, isolated_registry, tmp_path):
    versioned = versioned_method()
    task = write_task(tmp_path)
    study = tiny(task, "test-versioned")
    run_study(study, tmp_path / "out", quiet=True)
    versioned.version = "2"
    write_task(tmp_path, target=0.6)
    with pytest.raises(WorkbenchError) as refused:
        run_study(study, tmp_path / "out", quiet=True)
    message = str(refused.value)
    assert "holds 4 rows computed from other inputs" in message and "(the other 0 rows are kept)" in message
    assert "changed since (2 rows)" in message and "at version 2, its rows at 1 (4 rows)" in message


def test_rows_of_tasks_outside_the_resumed_grid_are_not_looked_at(in_process, tmp_path):
    task = write_task(tmp_path)
    out = tmp_path / "out"
    run_study(tiny(task), out, quiet=True)
    write_task(tmp_path, target=0.6)
    done = run_study(tiny(task), out, quiet=True, tasks=["toy-linear"])
    assert (done.computed, done.skipped) == (0, 2)


def layout_5(folder: Path) -> None:
    """``folder``'s store as layout 5 wrote it: without the identity columns."""
    with contextlib.closing(sqlite3.connect(folder / DATABASE)) as connection:
        kept = ", ".join(f'"{c}"' for c in TABLES["results"][0] if c not in IDENTITY_COLUMNS)
        connection.executescript(
            f"CREATE TABLE old AS SELECT {kept} FROM results; DROP TABLE results; ALTER TABLE old RENAME TO results;"
            "PRAGMA user_version = 5;"
        )


def test_rows_of_an_earlier_layout_are_kept_with_a_warning_or_recomputed(in_process, tmp_path, capsys):
    task = write_task(tmp_path)
    out = tmp_path / "out"
    run_study(tiny(task), out, quiet=True)
    layout_5(out)
    capsys.readouterr()
    done = run_study(tiny(task), out, quiet=True)
    err = capsys.readouterr().err.splitlines()
    assert done.computed == 0 and "earlier version (layout 5)" in err[0]
    assert err[1] == (
        f"workbench: warning: 4 rows of {out} were computed before rows recorded their task's content and method "
        "version (an earlier layout): they are kept unchecked (--recompute-changed computes them again)"
    )
    assert (rows(out)[list(IDENTITY_COLUMNS)] == "").all().all()
    done = run_study(tiny(task), out, quiet=True, recompute_changed=True)
    assert done.computed == 4 and set(rows(out)["task_hash"]) == {task_hash(task), task_hash("toy-linear")}


def test_the_summary_says_which_code_and_method_versions_computed_the_rows(in_process, tmp_path):
    from workbench.reports.summary import write_summary

    task = write_task(tmp_path)
    run_study(tiny(task), tmp_path / "out", quiet=True)
    text = write_summary(tmp_path / "out").read_text()
    assert f"Rows computed by {code_identity()} (4 rows); method versions: pseudoinverse 1 (4 rows)." in text


# --- the task hash: the task's content, wherever it lies ----------------------------------------


def test_the_task_hash_is_the_content_not_the_path_nor_the_comments(tmp_path):
    task = write_task(tmp_path)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    shutil.copy(task, elsewhere / "renamed.toml")
    assert task_hash(elsewhere / "renamed.toml") == task_hash(task)
    (elsewhere / "spaced.toml").write_text("# a comment\n" + task.read_text().replace(" = ", "   =   "))
    assert task_hash(elsewhere / "spaced.toml") == task_hash(task)
    assert task_hash(write_task(elsewhere, target=0.6)) != task_hash(task)
    packaged = Path(__file__).parents[1] / "workbench" / "model" / "tasks" / "toy-linear.toml"
    assert task_hash("toy-linear") == task_hash(packaged)


def test_the_task_hash_holds_the_urdf_bytes_not_its_path(tmp_path):
    robots = Path(__file__).parents[1] / "robots" / "descriptions"
    text = 'name = "arm"\nplant = {{ urdf = "{urdf}", frames = ["tool0"] }}\n'
    text += '[[sequences]]\nname = "a"\ntargets = [[0.1, 0.2, 0.3]]\n'
    for folder in ("a", "b"):
        (tmp_path / folder).mkdir()
        shutil.copy(robots / "ur5.urdf", tmp_path / folder / "ur5.urdf")
        (tmp_path / folder / "arm.toml").write_text(text.format(urdf="ur5.urdf"))
    assert task_hash(tmp_path / "a" / "arm.toml") == task_hash(tmp_path / "b" / "arm.toml")
    urdf = tmp_path / "b" / "ur5.urdf"
    urdf.write_bytes(urdf.read_bytes().replace(b"<robot", b"<robot ", 1))
    assert task_hash(tmp_path / "a" / "arm.toml") != task_hash(tmp_path / "b" / "arm.toml")


def test_a_resume_refusal_names_the_option_the_command_line_has(tmp_path, capsys):
    """The option the refusal names is the run command's."""
    with pytest.raises(SystemExit):
        main(["run", "--help"])
    assert "--recompute-changed" in capsys.readouterr().out
