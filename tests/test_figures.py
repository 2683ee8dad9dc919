"""The figures' choices, on small synthetic results tables with known answers."""

from __future__ import annotations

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


def test_a_multi_start_curve_is_its_best_so_far_ending_at_the_answer_it_returns():
    from workbench.reports.figures import ERROR_FLOOR, _curves

    records = pd.DataFrame(
        {
            "seed": [0] * 6 + [1] * 3,
            "iteration": [1, 2, 3, 4, 5, 5, 1, 2, 2],
            "kind": ["iterate"] * 5 + ["result"] + ["iterate", "iterate", "result"],
            "error": [1.0, 0.5, 0.8, 0.0, 0.2, 0.3, 0.9, 0.4, 0.4],
        }
    )
    curves = _curves(records, "iteration", best_so_far=True)
    assert curves[0].tolist() == [1.0, 0.5, 0.5, ERROR_FLOOR, 0.3]  # a zero at the floor; the answer last
    assert curves[1].tolist() == [0.9, 0.4, 0.4, 0.4, 0.4]  # carried forward after it stopped
    plain = _curves(records[records["kind"] == "iterate"], "iteration")
    assert plain[0].tolist() == [1.0, 0.5, 0.8, ERROR_FLOOR, 0.2]
