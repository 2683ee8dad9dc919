"""paper-fig14-15 and paper-fig16-17 at reduced size (3 seeds, ``quick``): the protocol they run
under, what they count as learned, and the qualitative findings that hold at that size."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
from shared import PAPER_SEEDS

from workbench.paper.reproduction import NOT_TESTABLE


def _run(paper_run, name: str) -> tuple[dict, pd.DataFrame, Path]:
    """Study ``name`` at reduced size: its record, rows and folder, with the files it must have written."""
    record, folder = paper_run.study(name)
    for written in ("results.csv", "measures.csv", "finding.json", "summary.md", "ablations.csv"):
        assert (folder / written).stat().st_size > 0, written
    assert json.loads((folder / "finding.json").read_text())["seeds"] == PAPER_SEEDS
    assert {p.suffix for p in (folder / "figures").iterdir()} >= {".png", ".svg"}
    assert "**Verdict:**" in (folder / "summary.md").read_text()
    return record, pd.read_csv(folder / "results.csv"), folder


def _protocol_fields(record: dict) -> None:
    """The finding's kind and learned share; the verdict opens with what was learned."""
    # the rule itself (alpha, momentum, update, the sensitivity rows) is test_protocol.py's, for every study
    assert record["kind"] == "existential"
    learned = record["learned"]
    assert learned["of"] == PAPER_SEEDS
    assert record["verdict"].split("Learned: ")[1].split(" ")[0] == str(learned["learned"])
    if learned["share"] < 0.5:
        assert "not testable under this protocol" in record["verdict"]
    assert len(record["headline"].split()) < 20


def test_fig14_15_runs_the_paper_state_units_and_judges_attraction_on_learned_networks(paper_run):
    from studies.paper_fig14_15 import ABLATIONS, PERFORMS, READING

    record, rows, folder = _run(paper_run, "paper-fig14-15")
    _protocol_fields(record)
    learner = record["params"]["learner"]
    # The state units as the paper states them: no decay, started at <0, 1>.
    assert (learner["radius"], learner["start_state"]) == (1.0, "unit")
    reading = rows[rows.protocol == READING]
    assert len(reading) == PAPER_SEEDS
    # Learned means the recall within tolerance and the own cycle on the buttons; the record counts them.
    learned = reading.learned_one_plan
    assert (~learned | (reading.satisfied_one_plan & (reading.own_off_one_target <= PERFORMS))).all()
    assert record["learned"]["learned"] == learned.sum()
    assert record["numbers"]["learned_two_share"] == reading.learned_two_plans.mean()
    # Without decay the own free-running cycle stays near the buttons on every seed that learned
    # the first cycle; with the learner's decay (r 0.9) from <0, 1> it spirals off them.
    assert (reading[reading.satisfied_one_plan].own_off_one_target < PERFORMS).all()
    decayed = rows[rows.protocol == next(iter(ABLATIONS))]
    assert (decayed.own_off_one_target > PERFORMS).all() and not decayed.learned_one_plan.any()
    assert set(pd.read_csv(folder / "ablations.csv").condition) == {READING, *ABLATIONS}


def test_fig16_17_runs_both_readings_of_trial_and_judges_plans_on_learned_seeds(paper_run):
    from studies.paper_fig16_17 import PAPER_TRIALS, QUICK_PASS_TRIALS, label, settings

    record, rows, folder = _run(paper_run, "paper-fig16-17")
    _protocol_fields(record)
    conditions = settings(quick=True)
    assert set(conditions) == {label("sequence"), label("pass", quick=True)}
    # No condition stops before its stated trial count (patience = trials); the pass reading runs
    # four sequence-trials per pass (twice the cap at this size).
    for name, params in conditions.items():
        assert (rows[rows.setting == name].trials == params["trials"]).all(), name
    assert conditions[label("sequence")]["trials"] == PAPER_TRIALS
    assert conditions[label("pass", quick=True)]["trials"] == QUICK_PASS_TRIALS
    paper, longer = rows[rows.setting == label("sequence")], rows[rows.setting == label("pass", quick=True)]
    # Learned = all four squares performed in recall; at 650 trials none is, and the recall error
    # is still falling with the longer reading.
    assert record["learned"]["learned"] == paper.satisfied.sum() == 0
    assert record["verdict_level"] == NOT_TESTABLE
    assert longer.max_error.median() < paper.max_error.median()
    # Nothing learned, nothing judged: the rule's counts over learned seeds are empty.
    assert record["numbers"]["vertical_learned_count"] == 0
    plans = [c for c in rows.columns if c.startswith("plan_")]
    assert len(plans) == 16 and rows[plans].abs().max().max() <= 1.0
    assert set(pd.read_csv(folder / "ablations.csv").condition) == set(conditions)
