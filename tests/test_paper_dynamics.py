"""The paper's dynamics studies at reduced size (3 seeds, ``quick``): each asserts its claim as
we measure it, and that its files are written.

paper-fig14-15, paper-fig16-17, paper-fig19, paper-interference.
"""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from studies import load
from workbench.reproduction import run_paper_study

SEEDS = 3


def _run(name: str, folder) -> tuple[dict, pd.DataFrame]:
    record = run_paper_study(load(name), folder, seeds=SEEDS, quick=True)
    for written in ("results.csv", "measures.csv", "finding.json", "summary.md"):
        assert (folder / written).stat().st_size > 0, written
    assert json.loads((folder / "finding.json").read_text())["seeds"] == SEEDS
    figures = list((folder / "figures").iterdir())
    assert {p.suffix for p in figures} >= {".png", ".svg"}
    assert "**Verdict:**" in (folder / "summary.md").read_text()
    return record, pd.read_csv(folder / "results.csv")


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    return tmp_path_factory.mktemp("paper_dynamics")


def test_fig14_15_learned_cycle_is_a_transient_not_an_attractor(folder):
    record, rows = _run("paper-fig14-15", folder / "fig14_15")
    default = rows[rows.radius == 0.9]
    assert default.satisfied_one_plan.all() and default.satisfied_two_plans.all()
    # From <0, 1> the first cycle is the learned one, yet ten cycles later the endpoint is far from
    # it (the square's half-side is 0.2): it has spiralled in to a point near the centre.
    assert (default.distance_last_cycle_from_01 > 0.1).all()
    assert (default.distance_last_cycle > default.distance_first_step).all()
    assert default.captured_by_own_plan.max() < 0.5
    # Oscillators that do not decay keep the learned (counterclockwise) cycle from <0, 1>.
    assert np.median(rows[rows.radius == 1.0].distance_last_cycle_from_01) < 0.03
    assert record["verdict_level"] == "not supported"


def test_fig16_17_paper_rule_fails_four_squares_and_plans_code_position(folder):
    record, rows = _run("paper-fig16-17", folder / "fig16_17")
    paper = rows[rows.setting == "paper's rule, 650 trials"]
    adam = rows[rows.setting == "Adam per pass, 3000 trials"]
    assert not paper.satisfied.any()
    assert adam.max_error.median() < 0.2 * paper.max_error.median()
    # The learned plans separate the squares by position, hardly by direction.
    assert adam.variance_share_direction.median() < 0.2
    assert (adam.variance_share_vertical + adam.variance_share_horizontal).median() > 0.8
    plans = [c for c in rows.columns if c.startswith("plan_")]
    assert len(plans) == 16 and rows[plans].abs().max().max() <= 1.0
    assert record["verdict_level"] == "not supported"


def test_fig19_obvious_assignment_and_free_endpoint_coarticulates(folder):
    record, rows = _run("paper-fig19", folder / "fig19")
    assert rows.obvious.all() and rows.satisfied.all()
    # Random postures put it a median 0.36 (5th percentile 0.22) from those buttons, the neutral
    # posture 0.16.
    assert (rows.free_nearest_mean < 0.15).all()
    assert not (folder / "fig19" / "ablations.csv").exists()


def test_interference_blocked_forgets_interspersed_keeps_both_only_with_momentum(folder):
    record, rows = _run("paper-interference", folder / "interference")
    # learning B moves A's recall error tenfold and beyond ten tolerances
    assert (rows.blocked_error_a_after_b > 10 * rows.blocked_error_a_before_b).all()
    assert (rows.blocked_error_a_after_b > 10 * 0.01).all()
    assert not rows.blocked_satisfied.any()
    # under the paper's rule interspersed learning has not reached both within the trials run
    assert not rows.interspersed_satisfied.any()
    table = pd.read_csv(folder / "interference" / "ablations.csv").set_index("learner")
    assert table.loc["defaults", "interspersed: share keeping both"] == 1.0
    assert table.loc["defaults", "blocked: share keeping both"] == 0.0
