"""Ratios to the best-known smoothness, the shifted geometric mean and the leaderboard, on small
synthetic results tables whose answers are worked out by hand."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from workbench.errors import TaskFileError
from workbench.model.taskfile import task_from_dict
from workbench.reports.standings import (
    SMOOTHNESS_FLOOR,
    TIME_SHIFT,
    best_known,
    common_tasks,
    leaderboard,
    shifted_geometric_mean,
    smoothness_ratios,
)
from workbench.reports.summary import summary_markdown

COLUMNS = [
    "study",
    "task",
    "label",
    "seed",
    "status",
    "satisfied",
    "smoothness",
    "max_error",
    "seconds_to_tol",
    "wall_s",
    "known_failure",
]


def table() -> pd.DataFrame:
    """Two tasks, three methods. On t1 the best satisfied smoothness is 1.0 (a, seed 0); b's
    smoother 0.5 misses its targets and must not count. On t2 the best is 2.0 (b, seed 1)."""
    rows = [
        ("s", "t1", "a", 0, "satisfied", True, 1.0, 1e-9, 0.001, 0.003, ""),
        ("s", "t1", "a", 1, "satisfied", True, 4.0, 1e-9, 0.003, 0.003, ""),
        ("s", "t1", "b", 0, "not_satisfied", False, 0.5, 0.3, np.nan, 0.1, "not_satisfied: too few units"),
        ("s", "t1", "b", 1, "satisfied", True, 2.0, 1e-3, 0.009, 0.1, "not_satisfied: too few units"),
        ("s", "t1", "c", 0, "failed", False, np.nan, np.nan, np.nan, 2.0, ""),
        ("s", "t2", "a", 0, "satisfied", True, 8.0, 1e-9, 0.001, 0.003, ""),
        ("s", "t2", "b", 1, "satisfied", True, 2.0, 1e-3, 0.009, 0.1, ""),
        ("s", "t2", "c", 0, "not_satisfied", False, 1.0, 0.2, np.nan, 2.0, ""),
    ]
    return pd.DataFrame(rows, columns=COLUMNS).assign(
        method=lambda f: f["label"],
        rms_error=lambda f: f["max_error"],
        iterations_to_tol=3.0,
        unit="iteration",
        shared_by=1,
        setup_s=0.0,
        message="",
        param_hash="h",
        max_step=lambda f: f["smoothness"] / 2,
        path_length_joint=lambda f: f["smoothness"],
        drift=np.nan,
    )


NO_REFERENCES = {"t1": None, "t2": None}


def test_the_shifted_geometric_mean_against_its_definition():
    assert shifted_geometric_mean([1.0, 4.0], 0.0) == pytest.approx(2.0)
    assert shifted_geometric_mean([0.0, 8.0], 1.0) == pytest.approx(math.sqrt(1.0 * 9.0) - 1.0)
    assert shifted_geometric_mean([2.0, np.nan, 2.0], TIME_SHIFT) == pytest.approx(2.0)
    assert math.isnan(shifted_geometric_mean([np.nan], 0.0))
    with pytest.raises(ValueError):
        shifted_geometric_mean([0.0, 1.0], 0.0)


def test_the_best_known_smoothness_counts_satisfied_rows_only():
    best = best_known(table(), NO_REFERENCES)
    assert best.loc["t1", "smoothness"] == 1.0 and best.loc["t1", "source"] == "a, seed 0"
    assert best.loc["t2", "smoothness"] == 2.0 and best.loc["t2", "source"] == "b, seed 1"


def test_a_stated_reference_is_the_best_known_even_where_a_row_is_smoother():
    best = best_known(table(), {"t1": 0.25, "t2": 3.0})
    assert best.loc["t1", "smoothness"] == 0.25 and best.loc["t1", "source"] == "the task's reference"
    assert best.loc["t2", "smoothness"] == 3.0  # a row below it uses its tolerance's slack: ratio < 1
    assert smoothness_ratios(table(), best)[6] == pytest.approx((2 + SMOOTHNESS_FLOOR) / (3 + SMOOTHNESS_FLOOR))


def test_a_task_with_no_satisfied_row_and_no_reference_has_no_best():
    rows = table()
    rows = rows[rows["task"] == "t2"].assign(satisfied=False, status="not_satisfied")
    best = best_known(rows, NO_REFERENCES)
    assert math.isnan(best.loc["t2", "smoothness"]) and best.loc["t2", "source"] == ""
    assert smoothness_ratios(rows, best).isna().all()


def test_smoothness_ratios_by_hand():
    rows = table()
    ratios = smoothness_ratios(rows, best_known(rows, NO_REFERENCES))
    e = SMOOTHNESS_FLOOR
    expected = [1.0, (4 + e) / (1 + e), np.nan, (2 + e) / (1 + e), np.nan, (8 + e) / (2 + e), 1.0, np.nan]
    np.testing.assert_allclose(ratios.to_numpy(), expected, rtol=1e-12)


def test_a_best_trajectory_that_does_not_move_gives_finite_ratios():
    rows = table().assign(task="t1")
    rows.loc[0, "smoothness"] = 0.0
    ratios = smoothness_ratios(rows, best_known(rows, {"t1": None}))
    assert ratios[0] == 1.0 and ratios[1] == pytest.approx((4 + SMOOTHNESS_FLOOR) / SMOOTHNESS_FLOOR)


def test_the_leaderboard_by_hand():
    board = leaderboard(table(), best_known(table(), NO_REFERENCES)).set_index("label")
    assert list(board.index) == ["a", "b", "c"]  # share satisfied 3/3, 2/3, 0/2
    a, b, c = board.loc["a"], board.loc["b"], board.loc["c"]
    assert (a["rows"], a["satisfied"], a["share_satisfied"]) == (3, 3, 1.0)
    assert (b["rows"], b["satisfied"]) == (3, 2) and b["share_satisfied"] == pytest.approx(2 / 3)
    assert (c["rows"], c["satisfied"], c["failed"]) == (2, 0, 1)
    e = SMOOTHNESS_FLOOR
    ratios_a = [1.0, (4 + e) / (1 + e), (8 + e) / (2 + e)]
    assert a["smoothness_ratio"] == pytest.approx(np.prod(ratios_a) ** (1 / 3))
    assert b["smoothness_ratio"] == pytest.approx(math.sqrt((2 + e) / (1 + e) * 1.0))
    assert math.isnan(c["smoothness_ratio"])
    s, limit = TIME_SHIFT, 2.0  # no limit given: the table's largest wall time
    assert a["wall_s"] == pytest.approx(0.003) and a["wall_s_satisfied"] == pytest.approx(0.003)
    # b's unsatisfied row counts at the limit; the satisfied rows' mean is beside it
    assert b["wall_s"] == pytest.approx(((limit + s) * (0.1 + s) ** 2) ** (1 / 3) - s)
    assert b["wall_s_satisfied"] == pytest.approx(0.1)
    assert c["wall_s"] == pytest.approx(limit) and math.isnan(c["wall_s_satisfied"])  # nothing satisfied
    assert a["seconds_to_tol"] == pytest.approx(((0.001 + s) ** 2 * (0.003 + s)) ** (1 / 3) - s)
    assert a["seconds_to_tol_satisfied"] == a["seconds_to_tol"]
    assert b["seconds_to_tol"] == pytest.approx(((limit + s) * (0.009 + s) ** 2) ** (1 / 3) - s)
    assert b["seconds_to_tol_satisfied"] == pytest.approx(0.009)  # its satisfied rows only
    assert c["seconds_to_tol"] == pytest.approx(limit) and math.isnan(c["seconds_to_tol_satisfied"])
    stated = leaderboard(table(), best_known(table(), NO_REFERENCES), time_limit=300.0).set_index("label")
    assert stated.loc["c", "wall_s"] == pytest.approx(300.0) and stated.loc["a", "wall_s"] == pytest.approx(0.003)
    assert (a["known_failures"], b["known_failures"], c["known_failures"]) == (0, 1, 0)
    assert not a["batched"]


def test_the_common_tasks_compare_methods_on_the_same_tasks():
    rows = table()
    rows = rows[rows["label"] != "c"]  # c satisfies nothing: with it no task is common
    assert common_tasks(table()) == [] and common_tasks(rows) == ["t1", "t2"]
    only_t2 = rows[~((rows["label"] == "b") & (rows["task"] == "t1"))]
    assert common_tasks(only_t2) == ["t2"]
    board = leaderboard(only_t2, best_known(only_t2, NO_REFERENCES)).set_index("label")
    e = SMOOTHNESS_FLOOR
    assert board.loc["a", "common_ratio"] == pytest.approx((8 + e) / (2 + e)) and board.loc["a", "common_rows"] == 1
    assert board.loc["b", "common_ratio"] == pytest.approx(1.0)


def test_the_summary_opens_with_the_leaderboard_and_keeps_unsatisfied_smoothness_apart():
    text = summary_markdown(table(), "Computed somewhere.", NO_REFERENCES)
    assert text.index("## Leaderboard") < text.index("## t1") < text.index("## t2")
    t1 = text[text.index("## t1") : text.index("## t2")]
    b_line = next(line for line in t1.splitlines() if line.startswith("| b |"))
    cells = [cell.strip() for cell in b_line.strip("|").split("|")]
    # satisfied; smoothness of the satisfied rows (one: 2.0) and its ratio; their error; the
    # unsatisfied rows' error and smoothness apart
    assert cells[1] == "1/2 (known failure)"
    assert cells[2] == "2" and cells[3] == "2" and cells[4] == "1.00e-03"
    assert cells[5] == "3.00e-01" and cells[6] == "0.5"
    assert "Best-known smoothness S*: 1 (a, seed 0)." in t1
    assert "- b: not_satisfied: too few units" in t1
    continuity = next(line for line in t1.splitlines()[t1.splitlines().index(b_line) + 1 :] if line.startswith("| b |"))
    assert [cell.strip() for cell in continuity.strip("|").split("|")] == [
        "b",
        "0.625 [0.25, 1]",
        "1.25 [0.5, 2]",
        "–",
    ]  # both rows ran


def test_a_batch_shared_time_reads_as_the_batch():
    rows = table().assign(shared_by=10, wall_s=0.25)
    text = summary_markdown(rows, "", NO_REFERENCES)
    assert "2.5 per batch of 10 seeds (0.25 each)" in text


def test_a_task_file_may_state_its_reference_smoothness():
    data = {
        "name": "tiny",
        "plant": "manipulator-1",
        "reference_smoothness": 0.42,
        "sequences": [{"targets": [[0.5, 0.0], [0.4, 0.1]]}],
    }
    assert task_from_dict(data).reference_smoothness == 0.42
    for bad in ("low", -1.0):
        with pytest.raises(TaskFileError, match="reference_smoothness"):
            task_from_dict({**data, "reference_smoothness": bad})


def test_the_stated_references_are_the_closed_form_optima():
    from workbench.model.standard_tasks import load_task

    a, b = 0.5, 0.4  # planar-2link's links; targets on the arc of radius 0.75 from -30 to +30 degrees
    task = load_task("planar-2link-arc")
    targets = np.array([step.target for step in task.sequences[0].steps])
    radius, angles = np.hypot(*targets.T), np.arctan2(targets[:, 1], targets[:, 0])
    assert np.allclose(radius, 0.75)
    elbow = np.arccos((0.75**2 - a**2 - b**2) / (2 * a * b))
    x1 = np.sin(angles - np.arctan2(b * np.sin(elbow), a + b * np.cos(elbow)))
    assert task.reference_smoothness == pytest.approx(0.5 * np.sum(np.diff(x1) ** 2), rel=1e-10)
    np.testing.assert_allclose(
        task.plant.fk(np.column_stack([x1, np.full(5, elbow / (np.pi / 4) - 1)])), targets, atol=1e-12
    )  # the closed form reaches every target
    paper = np.array([[1.0, 0.6, 0.0], [1.0, 0.4, 0.0]])
    assert load_task("toy-linear").reference_smoothness == pytest.approx(0.5 * np.sum(np.diff(paper, axis=0) ** 2))
