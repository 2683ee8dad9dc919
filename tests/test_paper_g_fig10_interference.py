"""paper-fig10 and paper-interference at reduced size (3 seeds, ``quick``): the protocol's rule,
learned-then-judged, the sensitivity table, and the qualitative findings that hold at that size."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from shared import PAPER_SEEDS

from workbench.model.standard_tasks import load_task
from workbench.paper.reproduction import HEADLINE_WORDS, NOT_TESTABLE, words


def _reduced(paper_run, name: str):
    record, folder = paper_run.study(name)
    return record, pd.read_csv(folder / "results.csv"), folder


@pytest.fixture(scope="session")
def fig10(paper_run):
    return _reduced(paper_run, "paper-fig10")


@pytest.fixture(scope="session")
def interference(paper_run):
    return _reduced(paper_run, "paper-interference")


def _follows_the_protocol(record: dict) -> None:
    # the rule itself (alpha, momentum, update, the sensitivity rows) is test_protocol.py's, for every study
    assert record["learned"]["of"] == PAPER_SEEDS and record["learned"]["at_twice_cap"] is not None
    assert record["kind"] == "typical"
    assert f"{record['learned']['learned']} of {PAPER_SEEDS} seeds" in record["verdict"]
    assert 0 < words(record["headline"]) < HEADLINE_WORDS


def test_fig10_the_shift_of_0_2_is_shifted_square():
    from studies.paper_fig10 import SHIFT, shifted_task

    task, stored = shifted_task(SHIFT), load_task("shifted-square")
    assert [s.name for s in task.sequences] == [s.name for s in stored.sequences] and task.sequences[0].cyclic
    assert np.allclose(
        [step.target for step in task.sequences[0].steps], [step.target for step in stored.sequences[0].steps]
    )
    assert task.tolerance == stored.tolerance and task.plant.name == stored.plant.name


def test_fig10_the_rule_reads_one_shift_and_both_halves_of_the_claim():
    from studies.paper_fig10 import NUMBERS, RULE

    def numbers(error, warm, scratch, faster=1.0):
        return {NUMBERS["error"]: error, NUMBERS["warm"]: warm, NUMBERS["scratch"]: scratch, NUMBERS["faster"]: faster}

    assert RULE.reading.judge(numbers(0.02, 50, 300)) == "supported"
    assert RULE.reading.judge(numbers(0.14, 50, 300)) == "partly supported"  # faster, not nearly solved
    assert RULE.reading.judge(numbers(0.02, 400, 300)) == "partly supported"
    assert RULE.reading.judge(numbers(0.14, np.inf, 300)) == "not supported"
    assert RULE.stricter.judge(numbers(0.02, 50, 300)) == "partly supported"  # not within the tolerance itself
    assert RULE.looser.judge(numbers(0.09, 50, 300)) == "supported"


def test_fig10_judged_on_the_learned_seeds_at_one_shift(fig10):
    from studies.paper_fig10 import AFTER, SHIFT, SHIFTS, rule_numbers

    record, rows, folder = fig10
    _follows_the_protocol(record)
    if rows.empty:  # fewer than half learned cyclic-square: the shifted squares were not run
        assert record["verdict_level"] == NOT_TESTABLE
        return
    firsts = rows[(rows["shift"] == SHIFT) & (rows.start == "after cyclic-square")]
    assert record["learned"]["learned"] == firsts.learned_cyclic_square.sum()
    assert record["numbers"] == pytest.approx(rule_numbers(rows), nan_ok=True)
    unlearned = rows.assign(learned_cyclic_square=False)
    assert all(np.isnan(v) for v in rule_numbers(unlearned).values())
    table = pd.read_csv(folder / "ablations.csv")
    assert list(table["shift"]) == list(SHIFTS) and list(table.role == "judged") == [s == SHIFT for s in SHIFTS]
    # previous learning generalises: on trial 5 the learned seeds are far nearer a solution than fresh networks
    learned = rows[rows.learned_cyclic_square & (rows["shift"] == SHIFT)].set_index(["seed", "start"])
    error = learned[f"error_trial_{AFTER}"].unstack("start")
    assert (error["after cyclic-square"] < 0.8 * error["from scratch"]).all()


def test_interference_the_rule_is_forgetting_against_keeping_both():
    from studies.paper_interference import RULE, TOLERANCE, N

    def numbers(after, worse, a_end=None, blocked_both=0.0, mixed_both=1.0):
        return {
            N["blocked_learned"]: 0.004,
            N["blocked_after"]: after,
            N["mixed_a"]: worse if a_end is None else a_end,
            N["mixed_worse"]: worse,
            N["blocked_both"]: blocked_both,
            N["mixed_both"]: mixed_both,
            N["tolerance"]: TOLERANCE,
        }

    assert RULE.reading.judge(numbers(0.17, 0.005)) == "supported"
    assert RULE.reading.judge(numbers(0.17, 0.02)) == "partly supported"  # forgets, interspersed misses
    assert RULE.reading.judge(numbers(0.005, 0.004, blocked_both=1.0)) == "not supported"  # blocked keeps A
    assert RULE.stricter.judge(numbers(0.17, 0.005)) == "supported"
    assert RULE.stricter.judge(numbers(0.05, 0.005)) == "not supported"  # forgets by less than 10 tolerances


def test_interference_equal_budgets_and_blocked_forgetting(interference):
    from studies.paper_interference import QUICK_CAP, rule_numbers

    record, rows, _ = interference
    _follows_the_protocol(record)
    assert "advice" in record["verdict"] and "advice" in record["measured"]
    assert (rows.interspersed_trials <= 2 * QUICK_CAP).all()
    assert (rows.blocked_trials_a <= QUICK_CAP).all() and (rows.blocked_trials_b <= QUICK_CAP).all()
    # learned is what the advice presupposes (each sequence learned in its block), never its outcome
    assert list(rows.learned) == list(rows.blocked_learned_a & rows.blocked_learned_b)
    assert record["numbers"] == pytest.approx(rule_numbers(rows), nan_ok=True)
    # learning B alone moves A's recall error tenfold and beyond ten tolerances, where A was learned
    learned_a = rows[rows.blocked_learned_a]
    assert len(learned_a) > 0
    assert (learned_a.blocked_error_a_after_b > 10 * learned_a.blocked_error_a_before_b).all()
    assert (learned_a.blocked_error_a_after_b > 10 * 0.01).all() and not rows.blocked_both_at_end.any()
