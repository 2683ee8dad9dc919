"""Messages that explain: a row that misses its targets says where and by how much (composed once,
in workbench.measure.metrics.judge, for every method); a mistyped name gets "did you mean";
``list`` prints whole first sentences; ``check`` names tasks by name; ``--tasks a b`` says to use
commas; an unknown method's list holds only methods that can be made here."""

from __future__ import annotations

import re

import numpy as np
import pytest

from workbench.cli import _first_sentence
from workbench.errors import UnknownNameError, did_you_mean
from workbench.interface import registry
from workbench.measure.metrics import MODEL_ERROR, judge, step_errors
from workbench.measure.solution import Solution
from workbench.model.standard_tasks import load_task
from workbench.running.catalogue import load_study


def zeros(task) -> list[np.ndarray]:
    return [np.zeros((len(s), task.plant.dof)) for s in task.sequences]


def test_a_row_that_misses_names_the_sequence_the_step_and_by_how_much():
    task = load_task("line-a")
    x = zeros(task)
    metrics, _ = judge(task, Solution(x=x, message="the solver's remark"))
    errors = step_errors(task, task.sequences[0], x[0])
    worst = int(np.argmax(errors))
    assert metrics.status == "not_satisfied"
    assert metrics.message == (
        f"missed the tolerance 0.01: worst at sequence {task.sequences[0].name!r} step {worst + 1} of "
        f"{len(errors)}, error {errors[worst]:.3g} ({errors[worst] - 0.01:.3g} over); "
        f"{int(np.sum(errors > 0.01))} of {len(errors)} steps over; the solver's remark"
    )


def test_with_several_sequences_it_counts_the_sequences_that_missed():
    task = load_task("four-squares")
    x = zeros(task)
    metrics, _ = judge(task, Solution(x=x))
    missed = sum(bool(np.any(step_errors(task, s, xs) > task.tolerance)) for s, xs in zip(task.sequences, x))
    assert re.search(rf"steps over, in {missed} of {len(task.sequences)} sequences$", metrics.message), metrics.message


def test_a_method_that_models_the_plant_has_its_model_error_named():
    task = load_task("line-a")
    metrics, _ = judge(task, Solution(x=zeros(task), info={MODEL_ERROR: 0.0421}))
    assert "its model of the plant errs by 0.0421 RMS at the postures it returned" in metrics.message


def test_a_satisfied_row_keeps_the_methods_message():
    task = load_task("toy-linear")  # x1 + x2 = 1.6, then x2 + x3 = 0.4
    metrics, _ = judge(task, Solution(x=[np.array([[0.8, 0.8, 0.0], [0.8, 0.2, 0.2]])], message="converged"))
    assert metrics.status == "satisfied" and metrics.message == "converged"


def test_every_method_gets_the_message_through_the_runner():
    from workbench.interface.registry import make
    from workbench.running.runner import run

    row = run(make("jacobian-transpose", max_iterations=2), load_task("two-arm"), 0).row()
    assert row["status"] == "not_satisfied" and row["message"].startswith("missed the tolerance 0.01: worst at")


@pytest.mark.parametrize(
    "load, typo, meant",
    [
        (registry.get, "pseudoinvers", "pseudoinverse"),
        (load_task, "cyclc-square", "cyclic-square"),
        (load_study, "compre", "compare"),
    ],
)
def test_a_typo_gets_did_you_mean_in_its_one_line(load, typo, meant):
    with pytest.raises(UnknownNameError) as caught:
        load(typo)
    message = str(caught.value)
    assert f"{typo!r} (did you mean {meant!r}?); available: " in message and "\n" not in message


def test_a_name_close_to_none_gets_no_suggestion():
    assert did_you_mean("zzzz", ["pseudoinverse", "trajopt"]) == ""


def test_the_unknown_method_list_holds_only_methods_that_can_be_made():
    with pytest.raises(UnknownNameError) as caught:
        registry.get("nope")
    listed = str(caught.value).split("available: ")[1].split(", ")
    assert listed == registry.available() and not set(listed) & set(registry.unavailable())


@pytest.mark.parametrize(
    "text, first",
    [
        ("Per-step control (eq. 8). More here.", "Per-step control (eq. 8)."),
        ("Figs. 8-9: under the protocol. Then", "Figs. 8-9: under the protocol."),
        ("After M. I. Jordan's paper. Next", "After M. I. Jordan's paper."),
        ("no full stop at all", "no full stop at all"),
    ],
)
def test_list_shows_a_whole_first_sentence(text, first):
    assert _first_sentence(text) == first


def test_check_names_a_task_file_by_its_task_name(workbench_main, tmp_path, monkeypatch):
    from workbench import testing

    path = tmp_path / "mine.toml"
    path.write_text('name = "mine"\nplant = "manipulator-1"\n[[sequences]]\ntargets = [[0.3, 0.1]]\n')
    results = [testing.CheckResult("check_a", str(path), True), testing.CheckResult("check_b", str(path), False, "why")]
    monkeypatch.setattr(testing, "check_method", lambda config, tasks: results)
    checked = workbench_main("check", "pseudoinverse", "--tasks", str(path))
    lines = checked.stdout.splitlines()
    assert checked.returncode == 1 and str(path) not in checked.stdout
    assert lines[1].split() == ["mine", "pass", "FAIL"] and lines[2] == "FAIL check_b[mine]: why"


@pytest.mark.parametrize(
    "words", [("run", "compare", "--tasks", "line-a", "two-arm"), ("run", "compare", "--methods", "a", "b")]
)
def test_space_separated_names_are_refused_saying_to_use_commas(workbench_main, words):
    ran = workbench_main(*words)
    assert ran.returncode == 2 and ran.stderr.count("\n") == 1
    assert "unrecognized arguments" in ran.stderr and "take comma-separated names: --tasks a,b" in ran.stderr
