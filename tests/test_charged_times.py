"""Failures charged (issue 30, item 1): a row that is not satisfied counts at the study's row time
limit in the leaderboard's times, the limit recorded by the run that computed the rows; the
leaderboard ranks by the ratio as printed; controls are left out of deciding the common tasks."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from workbench.interface.registry import load_plugin
from workbench.reports.standings import (
    LEADERBOARD_COLUMNS,
    TIME_SHIFT,
    best_known,
    charged_note,
    common_tasks,
    leaderboard,
    printed,
    row_time_limit,
    shifted_geometric_mean,
    time_limit_of,
)
from workbench.running.study import MethodSpec, Study
from workbench.running.study_runner import run_study
from workbench.store.results_io import read_runs, read_table

load_plugin("study_methods")


def rows(entries) -> pd.DataFrame:
    """A results table of ``(task, label, seed, satisfied, smoothness, wall_s, seconds_to_tol)``;
    an unsatisfied row is ``not_satisfied``, or ``failed`` where its smoothness is NaN."""
    frame = pd.DataFrame(
        entries, columns=["task", "label", "seed", "satisfied", "smoothness", "wall_s", "seconds_to_tol"]
    )
    status = np.where(frame["satisfied"], "satisfied", np.where(frame["smoothness"].isna(), "failed", "not_satisfied"))
    return frame.assign(
        study="s",
        method=frame["label"],
        status=status,
        max_error=np.where(frame["satisfied"], 1e-9, 0.5),
        shared_by=1,
        known_failure="",
    )


NO_REFERENCES = {"t1": None, "t2": None, "t3": None}


def quitter_and_steady() -> pd.DataFrame:
    """``quitter`` gives up at once on t1 (0.1 ms, unsatisfied) and takes 1 s on t2 and t3;
    ``steady`` satisfies all three in 0.5 s each; ``broken`` fails every row at once."""
    entries = []
    for seed in (0, 1):
        entries += [
            ("t1", "quitter", seed, False, 1.0, 1e-4, np.nan),
            ("t2", "quitter", seed, True, 1.0, 1.0, 0.9),
            ("t3", "quitter", seed, True, 1.0, 1.0, 0.9),
            ("t1", "steady", seed, True, 1.0, 0.5, 0.4),
            ("t2", "steady", seed, True, 1.0, 0.5, 0.4),
            ("t3", "steady", seed, True, 1.0, 0.5, 0.4),
            ("t1", "broken", seed, False, np.nan, 1e-5, np.nan),
            ("t2", "broken", seed, False, np.nan, 1e-5, np.nan),
            ("t3", "broken", seed, False, np.nan, 1e-5, np.nan),
        ]
    return rows(entries)


def test_a_method_that_fails_at_once_does_not_lead_on_time():
    results = quitter_and_steady()
    board = leaderboard(results, best_known(results, NO_REFERENCES), time_limit=300.0).set_index("label")
    ran = results[results["status"] != "failed"]
    uncharged = ran.groupby("label")["wall_s"].apply(lambda t: shifted_geometric_mean(t, TIME_SHIFT))
    assert uncharged["quitter"] < uncharged["steady"]  # the trap: over the rows that ran, it leads
    assert board["wall_s"].idxmin() == "steady"  # charged, it does not
    s = TIME_SHIFT
    assert board.loc["quitter", "wall_s"] == pytest.approx(((300 + s) * (1 + s) ** 2) ** (1 / 3) - s)
    assert board.loc["broken", "wall_s"] == pytest.approx(300.0)  # failing everything at once costs the most
    assert board.loc["quitter", "wall_s_satisfied"] == pytest.approx(1.0)
    assert board.loc["quitter", "seconds_to_tol"] == pytest.approx(((300 + s) * (0.9 + s) ** 2) ** (1 / 3) - s)
    assert board.loc["quitter", "seconds_to_tol_satisfied"] == pytest.approx(0.9)
    assert math.isnan(board.loc["broken", "seconds_to_tol_satisfied"])
    assert list(board.columns) == list(LEADERBOARD_COLUMNS)[1:]


def test_the_ranking_breaks_a_printed_tie_by_time():
    """Two methods whose ratios print alike (1.23) are ordered by charged time, not by the
    digits the page does not print; ratios that print differently still come first."""
    results = rows(
        [
            ("t1", "best", 0, True, 1.0, 9.0, 1.0),  # the best-known smoothness, 1.0
            ("t1", "smooth-but-slow", 0, True, 1.2341, 2.0, 1.0),
            ("t1", "rough-but-fast", 0, True, 1.2344, 1.0, 1.0),
            ("t1", "rougher-fastest", 0, True, 1.2400, 0.1, 1.0),
        ]
    )
    board = leaderboard(results)
    assert printed(board.set_index("label").loc["smooth-but-slow", "smoothness_ratio"]) == 1.23
    assert list(board["label"]) == ["best", "rough-but-fast", "smooth-but-slow", "rougher-fastest"]
    assert printed(1.23449) == 1.23 and printed(0.012345) == 0.0123 and math.isnan(printed(float("nan")))


def test_controls_are_left_out_of_the_common_tasks():
    results = quitter_and_steady()
    assert common_tasks(results) == []  # broken satisfies nothing
    assert common_tasks(results, controls=("broken",)) == ["t2", "t3"]
    assert common_tasks(results, controls=("broken", "quitter")) == ["t1", "t2", "t3"]
    board = leaderboard(results, time_limit=300.0, controls=("broken",)).set_index("label")
    assert board.loc["steady", "common_rows"] == 4 and board.loc["quitter", "common_rows"] == 4


def test_the_time_limit_comes_from_the_runs():
    table = quitter_and_steady()
    assert row_time_limit([{"rows": 4, "time_limit": 300.0}], table) == (300.0, "the row time limit, 300 s")
    limit, phrase = row_time_limit([{"time_limit": 120}, {"time_limit": 300.0}], table)
    assert limit == 300.0 and phrase == "the largest of the runs' row time limits (120, 300 s), 300 s"
    limit, phrase = row_time_limit([{"rows": 3}, {"time_limit": 60.0}], table)
    assert limit == 60.0 and phrase == "the row time limit, 60 s (1 of 2 runs did not record theirs)"
    limit, phrase = row_time_limit([{"rows": 3}], table)  # an older folder
    assert (limit, phrase) == (1.0, "the table's largest wall time, 1 s (limit not recorded)")
    assert row_time_limit([], table)[0] == 1.0
    note = charged_note("the row time limit, 300 s")
    assert "counts at the row time limit, 300 s, as qpbenchmark" in note and "\n" not in note


def test_a_run_records_its_time_limit_and_the_folder_charges_at_it(tmp_path):
    study = Study(
        "charged",
        "",
        tasks=("toy-linear",),
        seeds=1,
        methods=(MethodSpec("test-raiser"), MethodSpec("test-center")),
        figures=(),
    )
    run_study(study, tmp_path, quiet=True, time_limit=7.0)
    assert read_runs(tmp_path)[-1]["time_limit"] == 7.0
    limit, phrase = time_limit_of(tmp_path)
    assert (limit, phrase) == (7.0, "the row time limit, 7 s")
    board = leaderboard(read_table(tmp_path, "results.csv"), time_limit=limit).set_index("label")
    assert board.loc["test-raiser", "wall_s"] == pytest.approx(7.0)  # failed at once, charged the limit
    assert board.loc["test-center", "wall_s"] == pytest.approx(7.0)  # answered, unsatisfied: charged too
    assert math.isnan(board.loc["test-center", "wall_s_satisfied"])
