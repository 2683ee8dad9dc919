"""The paper's dynamics studies at reduced size (3 seeds, ``quick``): each asserts its claim as
we measure it, and that its files are written.

paper-fig14-15, paper-fig16-17, paper-fig19 (paper-interference: test_paper_g_fig10_interference.py).
"""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
from shared import PAPER_SEEDS

SEEDS = PAPER_SEEDS


def _run(paper_run, name: str) -> tuple[dict, pd.DataFrame, Path]:
    """Study ``name`` at reduced size (run once per test run, :class:`shared.PaperRun`): its
    record, rows and folder, with the files it must have written."""
    record, folder = paper_run.study(name)
    for written in ("results.csv", "measures.csv", "finding.json", "summary.md"):
        assert (folder / written).stat().st_size > 0, written
    assert json.loads((folder / "finding.json").read_text())["seeds"] == SEEDS
    figures = list((folder / "figures").iterdir())
    assert {p.suffix for p in figures} >= {".png", ".svg"}
    assert "**Verdict:**" in (folder / "summary.md").read_text()
    return record, pd.read_csv(folder / "results.csv"), folder


def test_fig14_15_periodic_orbit_training_makes_the_cycle_an_attractor_of_one_plan(paper_run):
    from studies.paper_fig14_15 import BEFORE, CAPTURE, PERFORMS

    _, rows, _ = _run(paper_run, "paper-fig14-15")
    periodic, before = rows[rows.protocol == "periodic"], rows[rows.protocol == BEFORE]
    # Trained on the state's periodic orbit, with the sensed endpoint fed back the network's own
    # cycle is on the buttons and draws most random starts onto them by cycle 10.
    assert (periodic.own_off_one_sensed < CAPTURE).all()
    assert periodic.capture_one_plan_sensed_buttons.median() >= 0.5
    # With the target units fed back the own cycle sits off the buttons (the model's error), so
    # no start is captured by the buttons, though the own cycle draws starts in.
    assert (periodic.own_off_one_target > CAPTURE).all()
    assert (periodic.capture_one_plan_target_buttons == 0).all()
    assert periodic.capture_one_plan_target_own.max() == 1.0
    # Two plans: the clockwise cycle is learned, the counter-clockwise one is not, and the absent
    # plan's cycle captures nothing.
    assert (periodic.own_off_two_sensed_cw < CAPTURE).all() and (periodic.own_off_two_sensed_ccw > PERFORMS).all()
    assert (periodic[[c for c in rows if c.startswith("capture_absent_plan")]] == 0).all().all()
    # Before (trials from <0, 1>, r 0.9, beta 0.05): the learned one-cycle transient is met, but
    # in free running the state decays and the endpoint spirals off the buttons.
    assert before.satisfied_one_plan.all() and before.satisfied_two_plans.all()
    assert (before.own_off_one_target > PERFORMS).all() and (before.own_off_one_sensed > PERFORMS).all()
    assert (before[[c for c in rows if c.startswith("capture_")]] == 0).all().all()


def test_fig16_17_per_pass_plans_code_the_vertical_before_the_squares_are_performed(paper_run):
    from studies.paper_fig16_17 import ERROR_BOUND, PRIMARY, settings

    record, rows, folder = _run(paper_run, "paper-fig16-17")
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
    table = pd.read_csv(folder / "ablations.csv")
    assert set(table.condition) == set(settings(quick=True))


def test_fig19_obvious_assignment_and_free_endpoint_coarticulates(paper_run):
    record, rows, folder = _run(paper_run, "paper-fig19")
    assert rows.obvious.all() and rows.satisfied.all()
    # Random postures put it a median 0.36 (5th percentile 0.22) from those buttons, the neutral
    # posture 0.16.
    assert (rows.free_nearest_mean < 0.15).all()
    assert not (folder / "ablations.csv").exists()
