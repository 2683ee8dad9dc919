"""Tests of ``paper-fig7`` and ``paper-fig11-12`` (issue 28's protocol: the calibrated alpha, the
seeds that learned judged, the sensitivity table), at reduced size."""

from __future__ import annotations

import re

import numpy as np
import pandas as pd
import pytest
from shared import PAPER_SEEDS

from workbench.paper.reproduction import CLAIM_KINDS, HEADLINE_WORDS, words

SEEDS = PAPER_SEEDS


def reduced(paper_run, name: str):
    """Paper study ``name`` at reduced size: its record, per-seed rows, ablation table and folder."""
    record, folder = paper_run.study(name)
    return record, pd.read_csv(folder / "results.csv"), pd.read_csv(folder / "ablations.csv"), folder


def _protocol_fields(record: dict, kind: str) -> None:
    """The fields issue 28 asks of these findings beside the rule (test_protocol.py holds every study to it)."""
    assert record["kind"] == kind and record["statistic"] == CLAIM_KINDS[kind]
    assert record["learned"]["of"] == SEEDS and record["learned"]["at_twice_cap"] is not None
    assert record["verdict"].startswith("Learned: ")
    assert 0 < words(record["headline"]) < HEADLINE_WORDS
    if record["learned"]["share"] < 0.5:
        assert "not testable under this protocol" in record["verdict"]


@pytest.fixture(scope="session")
def fig7(paper_run):
    return reduced(paper_run, "paper-fig7")


def test_fig7_rule_is_existential_on_the_most_distinct_postures_of_one_learned_network():
    from studies.paper_fig7 import MEDIAN_02, MOST, POOLED, RULE

    def numbers(most, median=1.0, pooled=1.0):
        return {MOST: most, MEDIAN_02: median, POOLED: pooled}

    assert [RULE.reading.judge(numbers(k)) for k in (3, 2, 1)] == ["supported", "partly supported", "not supported"]
    assert RULE.stricter.judge(numbers(4, median=2)) == "not supported"
    assert RULE.looser.judge(numbers(1, pooled=3)) == "supported"


def test_fig7_learned_then_judged_with_the_protocol_and_its_sensitivity(fig7):
    from studies.paper_fig7 import MOST, POOLED

    record, rows, table, folder = fig7
    _protocol_fields(record, "existential")
    assert record["learned"]["learned"] == rows.learned.sum()
    assert record["learned"]["at_twice_cap"] == pytest.approx(rows.learned_at_twice_cap.mean())
    learned = rows[rows.learned]
    if len(learned):
        assert record["numbers"][MOST] == learned.distinct_all.max()
    else:
        assert np.isnan(record["numbers"][MOST]) and np.isnan(record["numbers"][POOLED])
    assert (rows.distinct_reached <= rows.contexts_reached).all() and (rows.distinct_all <= 4).all()
    assert (rows["distinct_all_0.2"] <= rows.distinct_all).all()
    # a learned network performs every context, so it reaches the target in all four
    assert (learned.contexts_reached == 4).all()
    one, separate = table.itertuples()
    assert one.networks == SEEDS and separate.networks == 2 * SEEDS
    assert separate.distinct_pooled <= separate.postures_reaching_target


@pytest.mark.slow  # about 10 s quiet: a learner trained twice
def test_recall_at_a_cap_is_the_recall_of_a_run_stopped_there():
    """Continuing a run past the cap leaves its recall at the cap as a run one trial longer ends
    (a run's last trial is not applied: the network stops as the cap is spent)."""
    from studies._protocol import protocol
    from studies.paper_fig7 import runs
    from workbench.model.standard_tasks import load_task

    task = load_task("line-a")
    longer, metrics_longer, _ = runs(task, [0, 1], protocol(), 40, twice=True)
    shorter, metrics_shorter, _ = runs(task, [0, 1], protocol(recall_every=41), 41, twice=False)
    for a, b in zip(longer, shorter):
        np.testing.assert_allclose(a[0], b[0], atol=1e-6)
    assert [m.max_error for m in metrics_longer] == pytest.approx([m.max_error for m in metrics_shorter], abs=1e-6)


@pytest.fixture(scope="session")
def fig11_12(paper_run):
    return reduced(paper_run, "paper-fig11-12")


def test_fig11_12_swap_raise_is_the_change_of_smoothness_next_to_the_shared_button():
    from studies.paper_fig11_12 import lines_task, shared_steps, swap_raises

    task = lines_task()
    rng = np.random.default_rng(0)
    xs = [rng.uniform(-0.5, 0.5, (len(s), task.plant.dof)) for s in task.sequences]
    (i, j), raises = shared_steps(task), swap_raises(task, xs)
    for k, (step, other) in enumerate(((i, xs[1][j]), (j, xs[0][i]))):
        own, before, after = xs[k][step], xs[k][step - 1], xs[k][step + 1]
        d = other - own  # the swapped posture moves by d: the rise is |d|^2 + d . (2 x_i - x_{i-1} - x_{i+1})
        assert raises[k] == pytest.approx(d @ d + d @ (2 * own - before - after))
    xs[1][j] = xs[0][i]  # the same posture in both lines: no rise
    assert swap_raises(task, xs) == pytest.approx((0.0, 0.0))


def test_fig11_12_rule_reads_the_learned_seeds_with_the_margin_over_kappa_0():
    from studies.paper_fig11_12 import CO, CO_FLAT, DIFF, FLAT_DISTANCE, RULE, rule_numbers

    def judge(co, flat):
        return RULE.reading.judge({CO: co, CO_FLAT: flat, DIFF: co, FLAT_DISTANCE: 0.5})

    assert judge(0.6, 0.2) == "supported" and judge(0.6, 0.4) == "partly supported"
    assert judge(0.6, np.nan) == "partly supported" and judge(0.1, 0.0) == "not supported"
    rows = pd.DataFrame(
        {
            "condition": ["protocol"] * 3 + ["protocol, kappa = 0"] * 3,
            "learned": [True, True, False, True, False, False],
            "coarticulates": [True, False, False, False, False, False],
            "different": [True, True, False, True, False, False],
            "shared_distance": [1.0, 0.5, 2.0, 0.3, 2.0, 2.0],
        }
    )
    # the unlearned seeds are not counted: half of the two learned coarticulate, none at kappa = 0
    assert rule_numbers(rows) == {CO: 0.5, CO_FLAT: 0.0, DIFF: 1.0, FLAT_DISTANCE: 0.3}


def test_fig11_12_every_condition_and_seed_is_measured_and_judged(fig11_12):
    from studies.paper_fig11_12 import CONDITIONS, DIFFERENT, rule_numbers

    record, rows, table, folder = fig11_12
    _protocol_fields(record, "typical")
    assert list(rows.condition.unique()) == list(CONDITIONS) and len(rows) == len(CONDITIONS) * SEEDS
    fits = (rows.swap_raise_a > 0) & (rows.swap_raise_b > 0)
    assert (rows.coarticulates == (rows.learned & (rows.shared_distance > DIFFERENT) & fits)).all()
    smooth = rows[rows.condition == "protocol"]
    assert record["learned"]["learned"] == smooth.learned.sum()
    assert record["learned"]["at_twice_cap"] == pytest.approx(smooth.learned_at_twice_cap.astype(float).mean())
    assert rows[rows.condition != "protocol"].learned_at_twice_cap.isna().all()
    for _, line in table.iterrows():  # every seed's distance is in the table
        distances = rows[rows.condition == line.condition].shared_distance
        assert [float(d.strip("()")) for d in line["distance per seed ((unlearned))"].split()] == pytest.approx(
            distances.to_list(), abs=5e-4
        )
    assert record["numbers"] == pytest.approx(rule_numbers(rows), nan_ok=True)
    with np.load(folder / "figure_data.npz") as data:
        assert data["distances"].shape == (len(CONDITIONS), SEEDS)
        assert np.allclose(data["distances"].ravel(), rows.shared_distance)


def test_fig11_12_draws_the_seed_of_median_distance_among_the_learned(fig11_12):
    """The seed of median distance over the protocol's learned seeds (all seeds if none learned)."""
    _, rows, _, folder = fig11_12
    paper = rows[rows.condition == "protocol"]
    pool = paper[paper.learned] if paper.learned.any() else paper
    median = pool.sort_values("shared_distance", kind="stable").iloc[(len(pool) - 1) // 2]
    with np.load(folder / "figure_data.npz") as data:
        assert float(data["distance"]) == median.shared_distance
        assert re.match(rf"seed {median.seed}, nearest the median", str(data["which"]))
