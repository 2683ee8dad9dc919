"""paper-fig13, paper-fig18 and paper-fig19 under the protocol (issue 28), at reduced size (3 seeds,
fewer trials): the calibrated learning rate, what the seeds learned, the claim judged on the learned
seeds only by the statistic of its kind, and the sensitivity table."""

from __future__ import annotations

import re

import numpy as np
import pandas as pd
import pytest

from workbench.paper.reproduction import ROLES

OURS = ("paper-fig13", "paper-fig18", "paper-fig19")


@pytest.mark.parametrize("name", OURS)
def test_the_reading_runs_the_protocol_and_records_learned_and_sensitivity(paper_run, name):
    record, folder = paper_run.study(name)  # the rule itself is test_protocol.py's, for every study
    learned = record["learned"]
    assert learned["of"] == 3 and 0 <= learned["learned"] <= 3 and learned["cap"].endswith("trials")
    off_paper = record["variants"][ROLES.index("off-paper")]
    assert "off-paper" in off_paper["setting"] and "momentum 0.9" in off_paper["setting"]
    # the verdict opens (after any learning-rate dependence) with the share that learned, the headline too
    opening = re.sub(r"^The verdict depends on the learning rate: [^.]*\. ", "", record["verdict"])
    assert opening.startswith(f"{learned['learned']} of 3 ")
    assert record["headline"].startswith(f"{learned['learned']}/3 learned")


def _learned_rows(paper_run, name: str, flag: str) -> tuple[dict, pd.DataFrame, pd.DataFrame]:
    record, folder = paper_run.study(name)
    rows = pd.read_csv(folder / "results.csv")
    return record, rows, rows[rows[flag].astype(bool)]


def test_fig13_judged_on_the_learned_seeds_the_phase_alone_shrinks_the_cycle(paper_run):
    record, rows, on = _learned_rows(paper_run, "paper-fig13", "learned_satisfied")
    assert record["learned"]["learned"] == len(on) >= 1
    # the rule's numbers are the learned seeds' medians, not all seeds'
    assert record["numbers"]["median share between at 0.25"] == on["share_between_0.25"].median()
    assert record["numbers"]["least share between at 0.1"] == on["share_between_0.1"].min()
    # r unchanged: four quarter steps decay as r^4 where one learned step decayed as r, so every
    # fourth output drifts from its learned position by more than a quarter of the side (0.1)
    assert (on["largest_distance_to_learned"] > 0.1).all()
    assert (on["share_between_0.5"] == 1.0).all()  # yet every in-between endpoint is on its own stretch
    table = pd.read_csv(paper_run.study("paper-fig13")[1] / "ablations.csv").set_index("reparameterisation")
    radius = table.loc["phase / 4, r^(1/4)"]
    assert radius.median_largest_distance_to_learned < 0.05 and radius["median_share_between_0.25_of_segment"] >= 0.9
    assert "defaults" not in set(table.networks)  # the learner ablation is the sensitivity table now


def test_fig13_numbers_skip_seeds_that_did_not_learn():
    from studies.paper_fig13 import THRESHOLDS, _numbers

    rows = pd.DataFrame(
        {
            "learned_satisfied": [True, False, True],
            "largest_distance_to_learned_over_side": [0.1, 9.0, 0.3],
            **{f"share_between_{f:g}": [1.0, 0.0, 0.5] for f in THRESHOLDS},
        }
    )
    numbers = _numbers(rows)
    assert numbers["median share between at 0.25"] == 0.75 and numbers["least share between at 0.25"] == 0.5
    assert numbers["median largest distance to the learned positions / side"] == pytest.approx(0.2)
    assert np.isnan(_numbers(rows.assign(learned_satisfied=False))["median share between at 0.25"])


def test_fig18_judged_on_the_seeds_that_learned_without_noise(paper_run):
    from studies.paper_fig18 import CLEAN, NOISY, QUICK_TRIALS

    record, rows = paper_run.study("paper-fig18")[0], pd.read_csv(paper_run.study("paper-fig18")[1] / "results.csv")
    clean, noisy = rows[rows.condition == CLEAN], rows[rows.condition == NOISY]
    # learned: the noise-free network performs the sequence in the paper's recall
    assert list(clean.learned) == list(clean.recall_target_satisfied) == list(noisy.learned)
    assert record["numbers"]["seeds_learned"] == clean.learned.sum() == record["learned"]["learned"]
    on = noisy[noisy.learned]
    assert record["numbers"]["solved_noisy"] == on.solved.sum()
    # a distorted model runs every trial of the cap unless it solves it (no stop on a stall)
    assert (noisy.trials[~noisy.solved] == QUICK_TRIALS).all()
    # under steepest descent the failures are not saturation: few recalled units near their bounds
    assert noisy.recall_target_saturation.max() < 0.5
    assert noisy.descent_share.median() < clean.descent_share.median()
    table = pd.read_csv(paper_run.study("paper-fig18")[1] / "ablations.csv")
    assert not table.condition.str.contains("defaults").any()


def _frame(solved, trials, smoothness, recalled):
    return pd.DataFrame(
        {
            "solved": solved,
            "trials_to_tolerance": trials,
            "smoothness": smoothness,
            "recall_target_satisfied": recalled,
            "recall_sensed_satisfied": recalled,
        }
    )


def test_fig18_numbers_pair_the_learned_seeds_and_censor_the_unsolved():
    from studies.paper_fig18 import RULE, _numbers

    nan = float("nan")
    clean = _frame([True, True, True, False], [100, 200, 300, nan], [1.0, 1.0, 2.0, nan], [True, True, True, False])
    noisy = _frame([True, False, False, True], [150, nan, nan, 50], [1.5, nan, nan, 0.1], [True, False, False, True])
    n = _numbers(clean, noisy, 1500)
    # the fourth seed did not learn without noise, so its fast noisy solution is not counted
    assert n["seeds_learned"] == 3 and n["solved_noisy"] == 1
    assert n["trials_clean"] == 200 and n["trials_noisy"] == 1501  # two of three find none: more than the cap
    assert (n["smoothness_clean"], n["smoothness_noisy"]) == (1.0, 1.5)  # the same seed's, paired
    # one learned seed finding an exact solution suffices (existential), slower and rougher by the medians
    assert RULE.reading.judge(n) == "supported" and RULE.stricter.judge(n) == "partly supported"
    assert RULE.reading.judge(n | {"smoothness_noisy": 0.9}) == "partly supported"
    none = n | {"solved_noisy": 0, "solved_recall_target_noisy": 0, "solved_recall_sensed_noisy": 0}
    assert RULE.reading.judge(none) == "not supported" and RULE.looser.judge(none) == "not supported"


def test_fig19_judged_on_the_learned_seeds(paper_run):
    record, rows, on = _learned_rows(paper_run, "paper-fig19", "satisfied")
    numbers = record["numbers"]
    assert numbers["seeds learned"] == len(on) >= 1
    assert numbers["median free-endpoint distance"] == on.free_nearest_mean.median()
    # the learned seeds press each button with the endpoint on its side, and their free endpoint
    # stays nearer its previous or next button than random postures do
    assert on.obvious.all()
    assert numbers["median free-endpoint distance"] < numbers["random 5th percentile"]


def test_fig19_the_assignment_is_existential_coarticulation_typical():
    from studies.paper_fig19 import RULE

    n = {
        "seeds learned": 5,
        "seeds obvious": 1,
        "share obvious": 0.2,
        "median free-endpoint distance": 0.1,
        "random 5th percentile": 0.2,
        "random median": 0.36,
        "neutral posture": 0.16,
        "share of seeds below chance and the neutral posture": 1.0,
    }
    assert RULE.reading.judge(n) == "supported" and RULE.stricter.judge(n) == "partly supported"
    assert RULE.reading.judge(n | {"median free-endpoint distance": 0.25}) == "partly supported"
    assert RULE.looser.judge(n | {"median free-endpoint distance": 0.25}) == "supported"
    assert RULE.reading.judge(n | {"seeds obvious": 0, "median free-endpoint distance": 0.25}) == "not supported"
