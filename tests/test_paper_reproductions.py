"""The paper studies at reduced size (3 seeds, fewer trials): each asserts the qualitative
finding we measure, and the framework writes, resumes and reports honestly."""

from __future__ import annotations

import json
import re

import numpy as np
import pandas as pd
import pytest
from matplotlib.figure import Figure

import studies
from studies._paper import median_seed, shown_seed
from workbench.cli import main
from workbench.reproduction import Finding, Measure, PaperStudy, run_paper_study, run_suite

SEEDS = 3


@pytest.fixture(scope="module")
def findings(tmp_path_factory):
    """Each study's finding.json and results table, computed once at reduced size."""
    cache = {}

    def get(name: str) -> tuple[dict, pd.DataFrame]:
        if name not in cache:
            folder = tmp_path_factory.mktemp(name)
            record = run_paper_study(studies.load(name), folder, seeds=SEEDS, quick=True)
            cache[name] = (record, pd.read_csv(folder / "results.csv"))
            assert (folder / "summary.md").read_text().count(studies.load(name).claim[:40]) == 1
            assert list((folder / "figures").glob("*.png")) and list((folder / "figures").glob("*.svg"))
        return cache[name]

    return get


@pytest.fixture(scope="module")
def titles():
    """The figure titles (``suptitle``) drawn while the studies run, in order."""
    drawn = []
    original = Figure.suptitle
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(Figure, "suptitle", lambda self, text, **kw: drawn.append(text) or original(self, text, **kw))
        yield drawn


def test_median_seed_is_the_lower_middle_finite_value_ties_to_the_lowest():
    assert median_seed([3.0, 1.0, 2.0]) == 2
    assert median_seed([4.0, np.nan, 1.0, 3.0, 2.0]) == 4  # finite 4, 1, 3, 2: lower middle 2
    assert median_seed([np.nan, 5.0, 5.0, 5.0]) == 1
    assert median_seed([2.0, 1.0, 1.0, 2.0]) == 1
    assert median_seed([np.nan, np.nan]) is None
    assert shown_seed([np.nan, 0.5, 0.1], [7, 8, 9], "d") == (2, "seed 9, the median of d")
    assert shown_seed([np.nan], [7], "d") == (0, "seed 7: no seed has a value of d")


def test_measure_quartiles_and_text():
    m = Measure.of("x", [1.0, 2.0, 3.0, 4.0, np.nan])
    assert m.quartiles() == pytest.approx(tuple(np.percentile([1, 2, 3, 4], [50, 25, 75])))
    assert m.text().endswith("(4 of 5 seeds)")
    assert Measure.share("ok", [True, False, True]).text() == "2 of 3 seeds"
    assert Measure.of("none", [np.nan]).text() == "none of 1 seeds"


def test_toy_learner_and_trajopt_find_the_papers_pair(findings):
    record, rows = findings("paper-toy")
    assert record["supported"]
    assert (rows["distance_to_paper"] < 0.01).all() and rows["satisfied"].all()
    assert record["measures"][0]["optimum"] < 1e-6


def test_fig7_one_target_many_postures(findings):
    record, rows = findings("paper-fig7")
    postures = rows[rows["satisfied"]][[f"x{u}" for u in range(1, 7)]].to_numpy()
    assert len(postures) >= 4 and (rows["error_at_button"][rows["satisfied"]] <= 0.01).all()
    assert max(np.linalg.norm(a - b) for a in postures for b in postures) > 0.3


def test_fig9_cyclic_square_is_learned_in_the_papers_number_of_trials(findings):
    record, rows = findings("paper-fig9")
    assert rows["satisfied"].all()
    assert rows["trials_to_tolerance"].median() <= 2 * 77
    smoothness = next(m for m in record["measures"] if m["name"].startswith("smoothness"))
    assert smoothness["optimum"] < rows["smoothness"].min()  # trajopt's optimum is smoother


def test_fig10_previous_learning_generalises(findings):
    record, rows = findings("paper-fig10")
    assert (rows["error_after_5_warm"] < rows["error_after_5_scratch"]).all()


def test_fig11_12_verdict_follows_the_numbers(findings, titles):
    record, rows = findings("paper-fig11-12")
    both = rows[rows["satisfied"]]["shared_distance"]
    assert record["supported"] == bool(len(both) >= 0.8 * SEEDS and both.median() > 0.1)
    # separate networks per line reach the shared button with different postures
    assert rows["separate_networks_distance"].median() > 0.1
    # the figure draws the seed of median distance among the satisfied (among all if none is)
    title = next(t for t in titles if t.startswith("Figures 11-12"))
    shown = re.search(r"postures ([0-9.]+) apart \(learner; seed (\d+), the median", title)
    pool = both if len(both) else rows["shared_distance"]
    median = pool.sort_values(kind="stable").iloc[(len(pool) - 1) // 2]
    assert float(shown[1]) == pytest.approx(median, abs=5e-4)
    assert rows.shared_distance[rows.seed == int(shown[2])].item() == pytest.approx(median)


def test_fig13_the_arm_interpolates_between_learned_positions(findings):
    record, rows = findings("paper-fig13")
    assert record["supported"]
    assert (rows["share_between"] >= 0.9).all() and (rows["error_at_learned"] < 0.05).all()
    assert (rows["max_segment_distance"] < 0.2).all()


def test_fig18_distortion_biases_the_jacobian_and_hinders_learning(findings):
    record, rows = findings("paper-fig18")
    by = rows.groupby("noise_power")
    assert by["satisfied"].mean()[0.0] == 1.0
    assert by["satisfied"].mean()[1.0] < by["satisfied"].mean()[0.0]
    assert by["descent_share"].median()[0.5] < by["descent_share"].median()[0.0]


def _finding(seeds, figures, quick):
    return Finding([Measure.of("seed sum", [sum(seeds)])], True, "ok", pd.DataFrame({"seed": seeds}))


def _broken(seeds, figures, quick):
    raise RuntimeError("the simulation broke")


def test_a_done_study_is_skipped_and_other_seeds_recompute(tmp_path):
    calls = []
    study = PaperStudy("probe", "Fig. 0", "a claim", "a measure",
                       lambda s, f, q: calls.append(len(s)) or _finding(s, f, q), seeds=2)
    first = run_paper_study(study, tmp_path)
    again = run_paper_study(study, tmp_path)
    assert calls == [2] and again["skipped"] and first["measures"] == again["measures"]
    run_paper_study(study, tmp_path, seeds=3)
    assert calls == [2, 3]
    assert json.loads((tmp_path / "finding.json").read_text())["seeds"] == 3


def test_a_failing_study_is_a_failed_line_and_the_others_run(tmp_path):
    good = PaperStudy("good", "Fig. 1", "claim one", "m", _finding, seeds=2)
    bad = PaperStudy("bad", "Fig. 2", "claim two", "m", _broken, seeds=2)
    records = run_suite([bad, good], tmp_path, quiet=True)
    assert [r["status"] for r in records] == ["failed", "done"]
    assert "the simulation broke" in records[0]["verdict"]
    table = (tmp_path / "summary.md").read_text()
    assert "**failed**" in table and "**supported**" in table and "claim two" in table


def test_cli_runs_one_paper_study_and_rejects_grid_options(tmp_path, capsys):
    assert main(["run", "paper-toy", "--quick", "--seeds", "2", "--quiet", "--out", str(tmp_path)]) == 0
    assert "paper-toy" in capsys.readouterr().out and (tmp_path / "paper-toy" / "summary.md").exists()
    assert main(["run", "paper-toy", "--tasks", "line-a", "--out", str(tmp_path)]) == 2
    assert "--tasks does not apply" in capsys.readouterr().err
    assert main(["run", "compare", "--quick", "--out", str(tmp_path / "c")]) == 2


def test_every_paper_study_is_in_the_suite():
    suite = studies.load("paper")
    names = {n for n in studies.available() if isinstance(studies.load(n), PaperStudy)}
    assert set(suite.studies) == names


def test_the_same_seeds_give_the_same_rows(tmp_path):
    study = studies.load("paper-fig13")
    first = run_paper_study(study, tmp_path / "a", seeds=2, quick=True)
    second = run_paper_study(study, tmp_path / "b", seeds=2, quick=True)
    pd.testing.assert_frame_equal(pd.read_csv(tmp_path / "a" / "results.csv"), pd.read_csv(tmp_path / "b" / "results.csv"))
    assert first["measures"] == second["measures"] and first["verdict"] == second["verdict"]
