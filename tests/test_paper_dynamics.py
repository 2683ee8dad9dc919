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


def test_fig16_17_per_pass_plans_code_the_vertical_before_the_squares_are_performed(folder):
    from studies.paper_fig16_17 import ERROR_BOUND, PRIMARY, settings

    record, rows = _run("paper-fig16-17", folder / "fig16_17")
    # No condition stops before its stated trial count (patience = trials).
    for label, params in settings(quick=True).items():
        assert (rows[rows.setting == label].trials == params["trials"]).all(), label
    paper = rows[rows.setting == PRIMARY]
    longer = rows[rows.setting == "PAPER, rate 0.3, 1000 trials"]
    # At 650 trials PAPER does not yet perform the squares: no sequence within tolerance, the largest
    # recall error well above a quarter of a square's side; it is still falling by trial 1000.
    assert not paper.filter(like="satisfied_").any().any()
    assert paper.max_error.min() > ERROR_BOUND
    assert longer.max_error.median() < paper.max_error.median()
    # The learned plans separate the squares by their vertical position, beyond random plans, and
    # hardly by direction.
    assert paper.variance_share_vertical.median() > record["numbers"]["vertical_variance_chance95"]
    assert paper.variance_share_direction.max() < 0.1
    assert paper.vertical_unit.sum() >= 2
    plans = [c for c in rows.columns if c.startswith("plan_")]
    assert len(plans) == 16 and rows[plans].abs().max().max() <= 1.0
    table = pd.read_csv(folder / "fig16_17" / "ablations.csv")
    assert set(table.condition) == set(settings(quick=True))


def test_fig19_obvious_assignment_and_free_endpoint_coarticulates(folder):
    record, rows = _run("paper-fig19", folder / "fig19")
    assert rows.obvious.all() and rows.satisfied.all()
    # Random postures put it a median 0.36 (5th percentile 0.22) from those buttons.
    assert (rows.free_nearest_mean < 0.15).all()
    assert record["verdict_level"] == "supported"


def test_interference_blocked_forgets_interspersed_keeps_both(folder):
    record, rows = _run("paper-interference", folder / "interference")
    assert rows.interspersed_satisfied.all()
    assert (rows.blocked_error_a_before_b <= 0.01).all()
    assert (rows.blocked_error_a_after_b > 10 * 0.01).all()
    assert not rows.blocked_satisfied.any()
    assert record["verdict_level"] == "supported"
