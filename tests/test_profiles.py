"""Performance profiles and accuracy at several tolerances (issue 30, items 2 and 3): a profile
worked out by hand, the profile's properties on random tables, the accuracy shares against the
rows' max errors, and the figures and CSV drawn from a folder."""

from __future__ import annotations

import io

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from workbench.reports import profiles
from workbench.reports.figures import draw_accuracy, draw_profiles
from workbench.reports.standings import SMOOTHNESS_FLOOR, TIME_SHIFT, best_known, satisfied, smoothness_ratios
from workbench.store.task_records import write_task_records


def table(entries) -> pd.DataFrame:
    """Rows of ``(task, label, seed, status, smoothness, wall_s, max_error)``."""
    frame = pd.DataFrame(entries, columns=["task", "label", "seed", "status", "smoothness", "wall_s", "max_error"])
    return frame.assign(satisfied=frame["status"] == "satisfied", study="s", method=frame["label"])


E, S = SMOOTHNESS_FLOOR, TIME_SHIFT


def small() -> pd.DataFrame:
    """Two tasks x two seeds (four cells), three methods. Smoothness chosen so that, with the
    floor e, the ratios are round: a is best on (t1, 0) and ties b on (t2, 0); b is twice as rough
    as a on (t1, 0) and best alone on (t1, 1); c satisfies (t2, 1) alone and fails elsewhere."""
    return table(
        [
            ("t1", "a", 0, "satisfied", 1.0 - E, 0.009, 1e-3),
            ("t1", "a", 1, "not_satisfied", 0.1, 0.001, 0.5),
            ("t2", "a", 0, "satisfied", 3.0 - E, 0.004, 5e-6),
            ("t2", "a", 1, "not_satisfied", 0.1, 0.001, 0.5),
            ("t1", "b", 0, "satisfied", 2.0 - E, 0.029, 1e-7),
            ("t1", "b", 1, "satisfied", 5.0 - E, 0.039, 1e-9),
            ("t2", "b", 0, "satisfied", 3.0 - E, 0.001, 2e-10),
            ("t2", "b", 1, "not_satisfied", 9.0, 0.001, 0.5),
            ("t1", "c", 0, "failed", np.nan, 0.0, np.nan),
            ("t1", "c", 1, "failed", np.nan, 0.0, np.nan),
            ("t2", "c", 0, "failed", np.nan, 0.0, 1e-12),  # a failed row's error never counts
            ("t2", "c", 1, "satisfied", 8.0 - E, 0.099, 1e-6),
        ]
    )


HAND_CSV = """metric,label,tau,rho
smoothness,a,1,0.5
smoothness,b,1,0.5
smoothness,b,2,0.75
smoothness,c,1,0.25
time,a,1,0.25
time,a,2.5,0.5
time,b,1,0.5
time,b,3,0.75
time,c,1,0.25
"""
"""The profiles of :func:`small` by hand, per cell the ratio to the best of the methods satisfied
there. Smoothness (f = S + e): (t1, 0) a 1, b 2; (t1, 1) b alone; (t2, 0) a and b tie at 3;
(t2, 1) c alone. So a is best on 2 of 4 cells (0.5) and never within any tau elsewhere; b on 2,
and on a third within 2; c on 1. Time (f = wall + 1 ms): (t1, 0) a 0.010, b 0.030 (ratio 3);
(t1, 1) b alone; (t2, 0) b 0.002, a 0.005 (ratio 2.5); (t2, 1) c alone."""


def test_the_csv_is_the_profile_worked_out_by_hand():
    assert profiles.profiles_csv(small()) == HAND_CSV
    ratios = profiles.cell_ratios(small(), "smoothness")
    np.testing.assert_allclose(ratios.loc[("t1", 0)].to_numpy(), [1.0, 2.0, np.inf])
    assert ratios.loc[("t2", 0)].tolist()[:2] == [1.0, 1.0]  # a tie is exactly 1 for both
    assert ratios.loc[("t2", 1)].tolist() == [np.inf, np.inf, 1.0]


def test_the_smoothness_ratios_are_the_leaderboards_over_the_cells_best():
    """A cell's ratio is the row's smoothness ratio over the best one on the cell, whatever the
    task's best-known smoothness (a stated reference below every row changes nothing)."""
    rows = small()
    for references in ({"t1": None, "t2": None}, {"t1": 0.25, "t2": 0.5}):
        leader = smoothness_ratios(rows, best_known(rows, references))
        frame = rows.assign(r=leader).dropna(subset=["r"])
        frame["r"] = frame["r"] / frame.groupby(["task", "seed"])["r"].transform("min")
        mine = profiles.cell_ratios(rows, "smoothness")
        for row in frame.itertuples():
            assert mine.loc[(row.task, row.seed), row.label] == pytest.approx(row.r, rel=1e-11)


def test_rho_at_the_summarys_taus_and_its_table():
    rho = profiles.rho_at(small(), "smoothness")
    assert rho.loc["a"].tolist() == [0.5, 0.5, 0.5, 0.5]
    assert rho.loc["b"].tolist() == [0.5, 0.5, 0.75, 0.75]  # 2 is within tau = 2
    assert profiles.rho_at(small(), "time").loc["a"].tolist() == [0.25, 0.25, 0.25, 0.5]
    text = profiles.profile_table(small())
    assert "| b | 50% | 50% | 75% | 75% | 50% | 50% | 50% | 75% |" in text
    assert "the 4 (task, seed) cells" in text


def test_the_accuracy_shares_against_the_rows_max_errors():
    tolerances = {"t1": 0.01, "t2": 0.001}  # t2's scale is a tenth of t1's
    shares = profiles.accuracy_shares(small(), tolerances)
    assert list(shares.columns) == [1e-2, 1e-4, 1e-6, 1e-8]
    # thresholds: t1 1e-2, 1e-4, 1e-6, 1e-8; t2 1e-3, 1e-5, 1e-7, 1e-9
    assert shares.loc["a"].tolist() == [0.5, 0.25, 0.0, 0.0]  # 1e-3 on t1; 5e-6 on t2, within 1e-5 not 1e-7
    assert shares.loc["b"].tolist() == [0.75, 0.75, 0.75, 0.5]  # t1's 1e-7 misses 1e-8; 1e-9 and 2e-10 reach it
    assert shares.loc["c"].tolist() == [0.25, 0.25, 0.0, 0.0]  # 1e-6 on t2; its failed row's 1e-12 never counts
    at_tolerance = satisfied(small()).groupby(small()["label"]).sum() / 4
    assert shares[1e-2].tolist() == at_tolerance.tolist()  # the first level is the share satisfied
    text = profiles.accuracy_table(small(), tolerances)
    assert "| method | 1e-02 | 1e-04 | 1e-06 | 1e-08 |" in text and "| b | 75% | 75% | 75% | 50% |" in text


@st.composite
def random_tables(draw) -> pd.DataFrame:
    tasks = draw(st.integers(1, 3))
    seeds = draw(st.integers(1, 3))
    labels = draw(st.integers(1, 4))
    entries = []
    ratio = st.sampled_from([1.0, 1.0, 1.05, 1.5, 2.0, 3.0, 40.0])  # ties and round values on purpose
    for t in range(tasks):
        for seed in range(seeds):
            for m in range(labels):
                if draw(st.integers(0, 9)) == 0:
                    continue  # a label with no row in a cell: not satisfied there
                status = draw(st.sampled_from(["satisfied", "satisfied", "not_satisfied", "failed"]))
                entries.append((f"t{t}", f"m{m}", seed, status, draw(ratio), 0.01 * draw(ratio), 1e-3))
    if not entries:
        entries.append(("t0", "m0", 0, "failed", 1.0, 0.0, np.nan))
    return table(entries)


@settings(max_examples=30, deadline=None)
@given(random_tables())
def test_every_profile_rises_to_its_share_satisfied_and_the_best_are_counted(results):
    cells = profiles.cells(results)
    good = results[satisfied(results)]
    someone = good[["task", "seed"]].drop_duplicates()
    for metric in profiles.PROFILE_METRICS:
        steps = profiles.profile(results, metric)
        for label, (taus, rho) in steps.items():
            assert taus[0] == 1.0 and np.all(np.diff(taus) > 0)  # steps at distinct taus from 1
            assert np.all(np.diff(rho) >= 0) and 0 <= rho[0] and rho[-1] <= 1  # non-decreasing
            share = len(good[good["label"] == label]) / len(cells)
            assert rho[-1] == pytest.approx(share)  # ends at the method's share of cells satisfied
        at_one = sum(rho[0] for _, rho in steps.values())
        assert at_one >= len(someone) / len(cells) - 1e-12  # ties count for each
        grid = profiles.rho_at(results, metric, taus=(1.0, 1.5, 2.0, 50.0))
        for label, (taus, rho) in steps.items():  # rho_at agrees with the step function
            for tau in grid.columns:
                assert grid.loc[label, tau] == pytest.approx(rho[np.searchsorted(taus, tau, side="right") - 1])


def test_the_drawn_csv_and_figures(tmp_path):
    write_task_records(tmp_path, ["line-a", "toy-linear"])  # what draw_accuracy reads of each task
    results = small().replace({"task": {"t1": "line-a", "t2": "toy-linear"}})
    paths = draw_profiles(tmp_path, results) + draw_accuracy(tmp_path, results)
    names = sorted(path.relative_to(tmp_path).as_posix() for path in paths)
    assert names == [
        "figures/accuracy.png",
        "figures/accuracy.svg",
        "figures/profiles.csv",
        "figures/profiles.png",
        "figures/profiles.svg",
    ]
    text = (tmp_path / "figures" / "profiles.csv").read_text()
    assert text == profiles.profiles_csv(results)
    frame = pd.read_csv(io.StringIO(text))
    assert list(frame.columns) == ["metric", "label", "tau", "rho"]


def test_a_narrow_profile_labels_its_steps_readably(tmp_path, monkeypatch):
    """One task, one seed: the steps at tau 1.02 and 1.26 (the review's profiles.csv) can be read
    off the axis: at least two labelled ticks within each panel's range, none touching."""
    from test_figure_bounds import colliding_tick_labels, labelled_ticks

    from workbench.reports import figures

    drawn = []
    monkeypatch.setattr(figures, "save_figure", lambda figure, stem: drawn.append(figure) or [])
    results = table(
        [("t", "a", 0, "satisfied", 1.0 - E, 0.01 - S, 1e-9), ("t", "b", 0, "satisfied", 1.02 - E, 0.0126 - S, 1e-9)]
    )
    draw_profiles(tmp_path, results)
    [figure] = drawn
    assert colliding_tick_labels(figure) == []
    for ax in figure.axes:
        low, high = ax.get_xlim()
        labelled = labelled_ticks(ax.xaxis)
        assert len(labelled) >= 2 and all(low <= value <= high for value, _ in labelled), labelled
        assert all(float(text) >= 1 for _, text in labelled)  # plain numbers: 1, 1.05, 1.1, ...
