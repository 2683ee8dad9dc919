"""The reproduction's protocol (issue 28): one learning rate calibrated before any claim, the pass's
gradient as a mean, a claim judged only where the networks learned, and no paper study's protocol
run with a learning rule of its own."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

import studies._protocol as protocol_module
from methods.sequential_network.params import PAPER
from studies._paper import with_sequences
from studies._protocol import (
    REQUIRED,
    RULE_KEYS,
    SENSITIVITY_SEEDS,
    Calibration,
    calibrate,
    protocol,
    sensitivity_settings,
)
from workbench.interface.registry import make
from workbench.model.standard_tasks import load_task
from workbench.paper.reproduction import (
    NOT_TESTABLE,
    ROLES,
    Finding,
    Learned,
    Measure,
    PaperStudy,
    Reading,
    Rule,
    Variant,
    alpha_dependence,
    run_paper_study,
)
from workbench.running.catalogue import load_study


@pytest.fixture
def alpha_2(monkeypatch):
    """The protocol with a calibrated alpha of 2, without running the calibration."""
    monkeypatch.setattr(protocol_module, "calibrate", lambda: Calibration(2.0, ((2.0, 5),)))


@pytest.mark.parametrize("key", RULE_KEYS)
def test_the_protocol_refuses_a_learning_rule_of_a_study(key, alpha_2):
    with pytest.raises(ValueError, match=f"the protocol fixes {key}"):
        protocol(**{key: PAPER.get(key, 1.0)})


def test_the_protocol_is_paper_at_the_calibrated_rate_and_its_variants_are_labelled(alpha_2):
    settings = protocol(trials=10)
    assert settings == dict(PAPER) | {"pass_gradient": "mean", "learning_rate": 2.0, "trials": 10}
    variants = sensitivity_settings(trials=10)
    assert list(variants) == [role for role in ROLES if role != "alpha"]
    rates = {role: (o["learning_rate"], o["momentum"]) for role, (_, o) in variants.items()}
    assert rates == {"alpha / 3": (2.0 / 3, 0.0), "3 alpha": (6.0, 0.0), "off-paper": (pytest.approx(0.2), 0.9)}
    assert "off-paper" in variants["off-paper"][0] and all(o["trials"] == 10 for _, o in variants.values())


def test_calibration_takes_the_largest_rate_that_passes(monkeypatch):
    performed = {10.0: 1, 5.0: REQUIRED, 3.0: 5, 2.0: 0}
    asked = []
    monkeypatch.setattr(protocol_module, "performed", lambda a: asked.append(a) or performed.get(a, 5))
    found = protocol_module.calibrate.__wrapped__()
    assert found.alpha == 5.0 and asked == [10.0, 5.0]  # from the largest down, to the first that passes
    assert found.record()["tried"] == [
        {"alpha": 10.0, "performed": 1, "of": 5},
        {"alpha": 5.0, "performed": 4, "of": 5},
    ]
    monkeypatch.setattr(protocol_module, "performed", lambda a: REQUIRED - 1)
    with pytest.raises(RuntimeError, match="no learning rate"):
        protocol_module.calibrate.__wrapped__()


def test_a_pass_gradient_mean_is_the_sum_at_alpha_over_the_number_of_sequences():
    """Steepest descent is linear in alpha: the mean of m gradients at alpha is their sum at alpha / m."""
    task = with_sequences(load_task("line-a"), "two-lines", load_task("line-b"))
    common = dict(PAPER, model_trials=50, trials=12, patience=12)
    mean = make("sequential-network", **common, learning_rate=1.5).solve(task, 3)
    summed = make("sequential-network", **common | {"pass_gradient": "sum"}, learning_rate=0.75).solve(task, 3)
    apart = make("sequential-network", **common | {"pass_gradient": "sum"}, learning_rate=1.5).solve(task, 3)
    for a, b, c in zip(mean.x, summed.x, apart.x):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-10)
        assert np.abs(a - c).max() > 1e-6  # and the sum at alpha is another rule


def _study(numbers, learned: Learned | None, variants=()) -> PaperStudy:
    rule = Rule(
        Reading("supported if x >= 1", lambda n: "supported" if n["x"] >= 1 else "not supported"),
        Reading("x >= 2", lambda n: "supported" if n["x"] >= 2 else "not supported"),
        Reading("x >= 0", lambda n: "supported"),
    )

    def reproduce(seeds, quick):
        frame = pd.DataFrame({"seed": seeds})
        measures = [Measure.of("x", [numbers["x"]] * len(seeds))]
        return Finding(measures, "measured.", "x", frame, {}, numbers=numbers, learned=learned, variants=list(variants))

    return PaperStudy("probe", "Fig. 0", "a claim", "claim", "x", reproduce, lambda data, figures: [], rule, seeds=4)


def test_a_claim_where_fewer_than_half_learned_is_not_testable(tmp_path):
    few = Learned.of("the sequence performed", [True, False, False, False], "10 trials")
    record = run_paper_study(_study({"x": 5.0}, few), tmp_path / "few")
    assert record["verdict_level"] == NOT_TESTABLE
    assert set(record["sensitivity"].values()) == {NOT_TESTABLE}
    assert record["learned"] == {
        "what": "the sequence performed",
        "learned": 1,
        "of": 4,
        "share": 0.25,
        "cap": "10 trials",
        "at_twice_cap": None,
        "cap_decides": False,
    }
    summary = (tmp_path / "few" / "summary.md").read_text()
    assert "1 of 4 seeds (the sequence performed; cap 10 trials)" in summary and "not testable" in summary
    half = Learned.of("the sequence performed", [True, True, False, False], "10 trials", at_twice_cap=0.75)
    assert run_paper_study(_study({"x": 5.0}, half), tmp_path / "half")["verdict_level"] == "supported"
    assert not half.cap_decides and Learned.of("x", [True, False], "10 trials", at_twice_cap=0.25).cap_decides
    decided = Learned.of("the sequence performed", [True, False, False, False], "10 trials", at_twice_cap=0.5)
    run_paper_study(_study({"x": 5.0}, decided), tmp_path / "decided")
    assert (
        "with twice the cap, 50%, so the cap decides whether the claim is testable"
        in (tmp_path / "decided" / "summary.md").read_text()
    )


def _variants(*xs_and_learned) -> list[Variant]:
    return [Variant(role, role, 5, learned, f"x = {x}", {"x": x}) for role, (x, learned) in zip(ROLES, xs_and_learned)]


def test_a_verdict_that_changes_with_alpha_says_so_first(tmp_path):
    changing = _variants((0.0, 1.0), (5.0, 1.0), (5.0, 0.2), (5.0, 1.0))
    record = run_paper_study(_study({"x": 5.0}, None, changing), tmp_path / "changing")
    assert [v["verdict"] for v in record["variants"]] == ["not supported", "supported", NOT_TESTABLE, "supported"]
    assert record["verdict"].startswith(
        "The verdict depends on the learning rate: not supported at alpha / 3, supported at alpha "
        "(at 3 alpha too few seeds learned to judge). measured."
    )
    steady = _variants((5.0, 1.0), (5.0, 1.0), (5.0, 0.0), (0.0, 1.0))  # off-paper rows do not count
    record = run_paper_study(_study({"x": 5.0}, None, steady), tmp_path / "steady")
    assert record["verdict"] == "measured." and alpha_dependence(record) == ""


def test_every_paper_study_runs_its_protocol_at_the_calibrated_alpha(paper_run):
    """The test issue 28 asks for: a paper study whose protocol run sets a learning rule of its own
    (a hand-chosen alpha, momentum, another optimizer or update) fails here."""
    alpha = calibrate().alpha
    ruled = {key: protocol()[key] for key in RULE_KEYS}
    for record in paper_run.suite():
        name = record["study"]
        assert record["status"] == "done", name
        assert record["protocol"]["alpha"] == alpha, name
        learner = record["params"]["learner"]
        assert {key: learner[key] for key in RULE_KEYS} == ruled, name
        assert [v["role"] for v in record["variants"]] == list(ROLES), name
        few = min(record["seeds"], SENSITIVITY_SEEDS)
        assert [v["seeds"] for v in record["variants"]] == [few, record["seeds"], few, few], name
        if record["learned"] is not None and record["learned"]["share"] < 0.5:
            assert record["verdict_level"] == NOT_TESTABLE, name
        assert record["kind"] == load_study(name).kind
        assert record["learned"] is not None or record["kind"] == "optimum", name
