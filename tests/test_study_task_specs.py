"""Method specs restricted to some of a study's tasks (one label over plant families), and what the
summary and the figures make of the figures methods report in ``info`` (issue 27)."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from workbench.errors import WorkbenchError
from workbench.reports.figures import draw_evaluations
from workbench.reports.standings import best_known, reported
from workbench.reports.summary import reported_table
from workbench.running.study import MethodSpec, Study, cells
from workbench.running.study_runner import select_methods
from workbench.store.task_records import write_task_records

SPLIT = Study(
    name="split",
    description="one label, a setting per task",
    tasks=("line-a", "toy-linear"),
    methods=(
        MethodSpec("pseudoinverse", {"damping": 0.01}, "damped", ("line-a",)),
        MethodSpec("pseudoinverse", {"damping": 0.02}, "damped", ("toy-linear",)),
        MethodSpec("trajopt", {"starts": 2}, "trajopt"),
    ),
    seeds=2,
)


def test_a_spec_runs_only_on_its_tasks_and_one_label_spans_disjoint_task_sets():
    specs = select_methods(SPLIT, None)
    grid = cells(SPLIT, specs, list(SPLIT.tasks), 2)
    damped = {(c.task, c.overrides["damping"]) for c in grid if c.label == "damped"}
    assert damped == {("line-a", 0.01), ("toy-linear", 0.02)}
    assert len(grid) == 2 * 2 + 2 * 2  # damped once per task, trajopt on both, 2 seeds
    assert len({c.key for c in grid}) == len(grid)


@pytest.mark.parametrize(
    "methods, words",
    [
        (
            (
                MethodSpec("pseudoinverse", {"damping": 0.01}, "damped", ("line-a",)),
                MethodSpec("pseudoinverse", {"damping": 0.02}, "damped", ("line-a", "toy-linear")),
            ),
            "labelled 'damped'",
        ),
        (
            (
                MethodSpec("pseudoinverse", {"damping": 0.01}, "damped", ("line-a",)),
                MethodSpec("pseudoinverse", {"damping": 0.02}, "damped"),
            ),
            "labelled 'damped'",
        ),
    ],
)
def test_one_label_on_one_task_twice_is_refused(methods, words):
    study = Study(name="twice", description="", tasks=("line-a", "toy-linear"), methods=methods)
    with pytest.raises(WorkbenchError, match=words):
        select_methods(study, None)


def test_a_spec_on_a_task_the_study_does_not_have_is_refused():
    with pytest.raises(WorkbenchError, match="runs on 'two-arm', not a task of the study"):
        stray = MethodSpec("pseudoinverse", {}, "", ("two-arm",))
        Study(name="stray", description="", tasks=("line-a",), methods=(stray,))


def _rows() -> pd.DataFrame:
    """Two labels on one task, one of which reports plant evaluations and model errors in info."""
    info = [
        {"plant_evaluations": 1000 * k, "model_jacobian_error_task": 0.1 * k, "model_attempts": 1 + (k == 3)}
        for k in (1, 2, 3)
    ]
    frame = pd.DataFrame(
        {
            "study": "s",
            "task": "line-a",
            "label": ["learner"] * 3 + ["solver"] * 3,
            "seed": [0, 1, 2] * 2,
            "status": ["satisfied", "satisfied", "not_satisfied", "satisfied", "satisfied", "satisfied"],
            "satisfied": [True, True, False, True, True, True],
            "smoothness": [2.0, 4.0, 9.0, 1.0, 1.0, 1.0],
            "max_error": [0.001, 0.001, 0.5, 0.0, 0.0, 0.0],
            "iterations": [10, 20, 30, 1, 1, 1],
            "unit": ["trial"] * 3 + ["iteration"] * 3,
            "wall_s": [1.0, 2.0, 3.0, 0.1, 0.1, 0.1],
            "known_failure": "",
            "info": [json.dumps(i) for i in info] + ["", "{}", json.dumps({"other": 1})],
        }
    )
    return frame


def test_reported_figures_are_read_from_info_and_nan_where_a_row_has_none():
    figures = reported(_rows())
    assert figures["plant_evaluations"].tolist()[:3] == [1000, 2000, 3000]
    assert figures["plant_evaluations"].iloc[3:].isna().all()
    assert figures["reidentified"].tolist() == [False, False, True, False, False, False]
    assert reported(_rows().drop(columns="info")).empty
    assert reported(_rows().assign(info="")).empty


def test_the_summary_tabulates_reported_figures_for_the_labels_that_report_them():
    rows = _rows()
    table = reported_table(rows, best_known(rows, {"line-a": None}))
    lines = table.splitlines()
    assert len(lines) == 3 and lines[2].startswith("| learner | 2/3 |")
    cells = [cell.strip() for cell in lines[2].split("|")]
    # x best: the satisfied rows' ratios 2 and 4 to the best known 1 (the solver), median 3
    assert float(cells[3]) == pytest.approx(3.0, rel=1e-2)
    assert cells[4] == "20 trials"  # the median iterations in the label's own unit
    assert float(cells[6]) == 2000 and cells[-2] == "1 of 3"
    assert reported_table(rows.assign(info=""), best_known(rows)) == ""


def test_the_evaluations_figure_is_drawn_only_where_rows_report_them(tmp_path):
    rows = _rows()
    write_task_records(tmp_path, sorted(rows.task.unique()))  # what a study's run writes into its folder
    paths = draw_evaluations(tmp_path, rows)
    assert {p.name for p in paths} == {"evaluations.png", "evaluations.svg"}
    assert all(p.stat().st_size > 0 for p in paths)
    assert draw_evaluations(tmp_path / "none", rows.assign(info=np.full(len(rows), ""))) == []
