"""A study folder's tasks.json, missing, damaged or of another format: one line saying which and
pointing to the mend that keeps the rows (running the study into the folder again, a resume),
never to ``--fresh``; and that resume does mend it."""

from __future__ import annotations

import json

import pytest

from workbench.errors import WorkbenchError
from workbench.store.task_records import TASKS, read_task_records, task_records_for, write_task_records

RESUME = "run its study into it again with the options it was run with"


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """A folder whose tasks.json records toy-linear, as a study's run writes it, and its bytes."""
    folder = tmp_path_factory.mktemp("recorded")
    write_task_records(folder, ["toy-linear"])
    return folder, (folder / TASKS).read_bytes()


def record(folder, **changes) -> bytes:
    """``folder``'s tasks.json with ``changes`` made to its toy-linear record."""
    data = json.loads((folder / TASKS).read_text())
    data["tasks"]["toy-linear"].update(changes)
    return json.dumps(data).encode()


DAMAGE = {
    # name: (what tasks.json holds, given the recorded folder; the one line's words after "DIR ")
    "garbage": (lambda folder: b"garbage\n", "has a damaged tasks.json (not JSON: Expecting value"),
    "cut-short": (lambda folder: (folder / TASKS).read_bytes()[:40], "has a damaged tasks.json (not JSON: "),
    "not-utf-8": (lambda folder: b"\xff\xfe{}", "has a damaged tasks.json (not UTF-8 text)"),
    "a-list": (lambda folder: b"[1, 2]", "has a damaged tasks.json (not a record of each task)"),
    "no-format": (lambda folder: b'{"tasks": {}}', "has a damaged tasks.json (not a record of each task)"),
    "no-tasks": (lambda folder: b'{"format": 1}', "has a damaged tasks.json (not a record of each task)"),
    "a-broken-record": (
        lambda folder: record(folder, tolerance="tight"),
        "has a damaged tasks.json (not a record of each task)",
    ),
    "an-older-format": (
        lambda folder: b'{"format": 0, "tasks": {}}',
        "has a tasks.json of format 0, not 1 (written by another version of the workbench)",
    ),
}


@pytest.mark.parametrize("damage", sorted(DAMAGE))
def test_a_damaged_tasks_json_says_so_and_a_resume_mends_it(damage, recorded, tmp_path):
    folder, original = recorded
    contents, words = DAMAGE[damage]
    (tmp_path / TASKS).write_bytes(contents(folder))
    with pytest.raises(WorkbenchError) as refused:
        read_task_records(tmp_path)
    message = str(refused.value)
    assert message.startswith(f"{tmp_path} {words}") and "\n" not in message, message
    assert RESUME in message and "--fresh" not in message and "older workbench" not in message
    write_task_records(tmp_path, ["toy-linear"])  # what a resume writes before computing
    assert (tmp_path / TASKS).read_bytes() == original


def test_a_missing_tasks_json_is_from_an_older_workbench(tmp_path):
    with pytest.raises(WorkbenchError) as refused:
        read_task_records(tmp_path)
    assert str(refused.value) == (
        f"{tmp_path} has no tasks.json (a folder written by an older workbench?): {RESUME}: a resume, "
        f"which keeps its rows and writes tasks.json anew (workbench run STUDY ... --out {tmp_path})"
    )


def test_a_task_without_a_record_says_to_run_it_again(recorded):
    folder, _ = recorded
    assert set(task_records_for(folder, ["toy-linear"])) == {"toy-linear"}
    with pytest.raises(WorkbenchError) as refused:
        task_records_for(folder, ["toy-linear", "line-a"])
    assert str(refused.value).startswith(
        f"{folder} holds rows of task 'line-a' but its tasks.json no record of it (rows from an older "
        f"workbench?): {RESUME}, its tasks including 'line-a': a resume"
    )
    assert "--fresh" not in str(refused.value)


def test_a_tasks_json_that_cannot_be_opened_says_why(tmp_path):
    (tmp_path / TASKS).mkdir()  # a rerun could not write it either: no rerun is suggested
    with pytest.raises(WorkbenchError, match=r"tasks.json cannot be read: Is a directory$"):
        read_task_records(tmp_path)
