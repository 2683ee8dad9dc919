"""The figures' choices, on small synthetic results tables with known answers."""

from __future__ import annotations

import numpy as np
import pandas as pd

from workbench.reports.figures import best_rows


def test_the_best_seed_is_the_smoothest_satisfied_else_the_least_error():
    rows = pd.DataFrame(
        [
            # label a: two satisfied rows and a smoother unsatisfied one: the smoothest satisfied wins
            ("t", "a", 0, "satisfied", True, 0.005, 0.50),
            ("t", "a", 1, "satisfied", True, 0.008, 0.30),
            ("t", "a", 2, "not_satisfied", False, 0.50, 0.01),
            # label b: none satisfied: the least error wins, not the smoothest (an arm barely moving)
            ("t", "b", 1, "not_satisfied", False, 0.83, 0.10),
            ("t", "b", 9, "not_satisfied", False, 0.025, 0.40),
            ("t", "b", 4, "failed", False, float("nan"), float("nan")),
            # label c: a tie in error goes to the lowest seed
            ("t", "c", 7, "not_satisfied", False, 0.1, 0.2),
            ("t", "c", 3, "not_satisfied", False, 0.1, 0.9),
        ],
        columns=["task", "label", "seed", "status", "satisfied", "max_error", "smoothness"],
    )
    chosen = best_rows(rows).set_index("label")["seed"].to_dict()
    assert chosen == {"a": 1, "b": 9, "c": 3}


def test_a_multi_start_curve_is_its_best_so_far_and_the_answer_it_returns_stands_apart():
    from workbench.reports.figures import ERROR_FLOOR, _curves, _returned

    records = pd.DataFrame(
        {
            "seed": [0] * 6 + [1] * 3,
            "iteration": [1, 2, 3, 4, 5, 5, 1, 2, 2],
            "seconds": [0.1, 0.2, 0.3, 0.4, 0.5, 0.5, 0.2, 0.4, 0.4],
            "kind": ["iterate"] * 5 + ["result"] + ["iterate", "iterate", "result"],
            # seed 0 returns 0.3 (its rule chose it: trajopt's smoothest within tolerance), not its 0
            "error": [1.0, 0.5, 0.8, 0.0, 0.2, 0.3, 0.9, 0.4, 0.4],
        }
    )
    curves = _curves(records, "iteration", best_so_far=True)
    assert curves[0].tolist() == [1.0, 0.5, 0.5, ERROR_FLOOR, ERROR_FLOOR]  # a zero at the floor; never rises
    assert curves[1].tolist() == [0.9, 0.4, 0.4, 0.4, 0.4]  # carried forward after it stopped
    assert _returned(records, "iteration") == (3.5, 0.35)  # medians over the seeds' result records
    assert _returned(records[records["kind"] == "iterate"], "seconds") is None
    plain = _curves(records[records["kind"] == "iterate"], "iteration")
    assert plain[0].tolist() == [1.0, 0.5, 0.8, ERROR_FLOOR, 0.2]


def test_best_so_far_curves_never_rise_on_every_seed_and_both_axes():
    from workbench.reports.figures import _curves

    rng = np.random.default_rng(3)
    records = pd.DataFrame(
        {
            "seed": np.repeat(np.arange(4), 50),
            "iteration": np.tile(np.arange(1, 51), 4),
            "seconds": np.cumsum(rng.uniform(0.0, 0.01, 200)),
            "kind": np.tile(["iterate"] * 49 + ["result"], 4),
            "error": rng.lognormal(-10, 4, 200) * rng.choice([0.0, 1.0], 200, p=[0.1, 0.9]),
        }
    )
    for by in ("iteration", "seconds"):
        curves = _curves(records, by, best_so_far=True)
        steps = np.diff(curves.to_numpy(), axis=0)
        assert (steps[~np.isnan(steps)] <= 0).all()
        assert not (np.diff(_curves(records, by).to_numpy(), axis=0) <= 0).all()  # the plain ones do rise


def test_a_median_is_over_the_same_seeds_all_along():
    from workbench.reports.figures import common_seeds

    curves = pd.DataFrame(
        {0: [0.2, 1e-12, 1e-12, 1e-12], 1: [np.nan, np.nan, 0.2, 1e-12], 2: [np.nan] * 4},
        index=[0.001, 0.002, 0.003, 0.004],
    )
    kept = common_seeds(curves)
    assert kept.index.tolist() == [0.003, 0.004] and kept.columns.tolist() == [0, 1]


def test_errors_are_in_metres_for_a_urdf_robot_and_workspace_units_for_the_papers_arms():
    from workbench.model.plants import length_unit
    from workbench.reports.figures import _length_units
    from workbench.store.task_records import TaskRecord, task_record

    panda, arm = TaskRecord.of(task_record("panda-circle")), TaskRecord.of(task_record("line-a"))
    assert (length_unit(panda.plant), length_unit(arm.plant)) == ("m", "workspace units")
    assert _length_units([panda, arm]) == "m or workspace units, by task"


def test_a_figure_legend_takes_the_most_columns_that_fit_across_the_figure():
    from matplotlib.figure import Figure

    from workbench.reports.plotting import LEGEND_SHARE, figure_legend

    labels = [f"method {k} with a label of some length (10 seeds)" for k in range(6)]
    for inches, most in ((4.0, 4), (16.0, 4), (16.0, 2)):
        figure = Figure(figsize=(inches, 3.0), layout="constrained")
        ax = figure.subplots()
        handles = [ax.plot([0, 1], [k, k])[0] for k in range(len(labels))]
        legend = figure_legend(figure, handles, labels, most=most, fontsize=7)
        assert figure.legends == [legend] and legend.get_window_extent().width <= LEGEND_SHARE * figure.bbox.width
        figure.draw_without_rendering()  # places the legend's texts
        columns = len({round(text.get_window_extent().x0) for text in legend.get_texts()})
        assert columns == (1 if inches == 4.0 else most)  # 4 inches: one column; 16: all it may


def test_a_saved_figure_is_laid_out_once_for_both_formats(tmp_path, monkeypatch):
    from matplotlib.figure import Figure
    from matplotlib.layout_engine import ConstrainedLayoutEngine

    from workbench.reports.figures import FORMATS, save_figure

    runs = []
    execute = ConstrainedLayoutEngine.execute
    monkeypatch.setattr(ConstrainedLayoutEngine, "execute", lambda self, fig: runs.append(fig) or execute(self, fig))
    figure = Figure(figsize=(3.0, 2.0), layout="constrained")
    figure.subplots().set_title("a title")
    paths = save_figure(figure, tmp_path / "one")
    assert [p.suffix for p in paths] == list(FORMATS) and all(p.stat().st_size > 1000 for p in paths)
    assert runs == [figure]
