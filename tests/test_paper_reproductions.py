"""The paper studies at reduced size (3 seeds, fewer trials): each asserts the qualitative
finding we measure, and the framework writes, resumes and reports honestly."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
from matplotlib.figure import Figure
from shared import PAPER_SEEDS

from studies._paper import median_seed, shown_seed
from studies._protocol import calibrate
from workbench.cli import main
from workbench.errors import WorkbenchError
from workbench.paper.reproduction import (
    CLAIM_KINDS,
    HEADLINE_WORDS,
    SHORT_CLAIM_WORDS,
    VERDICTS,
    Finding,
    Measure,
    PaperStudy,
    Reading,
    Rule,
    paper_folders,
    run_paper_study,
    run_suite,
    words,
    write_paper_summaries,
)
from workbench.reports.figures import save_figure
from workbench.running.catalogue import load_study, study_names
from workbench.store.provenance import describe

SEEDS = PAPER_SEEDS


@pytest.fixture(scope="session")
def suite(paper_run):
    """The paper suite at reduced size in one folder (``run_suite``), its studies run once per
    test run: the folder and its records."""
    return paper_run.folder, paper_run.suite()


@pytest.fixture
def findings(suite):
    """A study's finding.json record and results table from the suite's run."""
    folder, records = suite
    by_name = {r["study"]: r for r in records}
    return lambda name: (by_name[name], pd.read_csv(folder / name / "results.csv"))


def test_every_study_runs_and_writes_its_folder(suite):
    folder, records = suite
    assert [r["status"] for r in records] == ["done"] * len(load_study("paper").studies)
    for record in records:
        study = folder / record["study"]
        assert (study / "summary.md").read_text().count(load_study(record["study"]).claim[:40]) == 1
        assert list((study / "figures").glob("*.png")) and list((study / "figures").glob("*.svg"))


def test_short_claims_and_headlines_are_short(suite):
    for name in load_study("paper").studies:
        assert 0 < words(load_study(name).short_claim) < SHORT_CLAIM_WORDS, name
    for record in suite[1]:
        assert 0 < words(record["headline"]) < HEADLINE_WORDS, record["headline"]


def test_the_suite_summary_is_a_short_table_then_a_section_per_study(suite):
    folder, records = suite
    text = (folder / "summary.md").read_text()
    table = [line for line in text.splitlines() if line.startswith("| [paper-")]
    assert len(table) == len(records)
    for line in table:
        cells = line.strip("|").split(" | ")
        assert len(cells) == 9 and max(len(c) for c in cells) <= 200, line
        assert cells[3] == f"{calibrate().alpha:g}" and re.fullmatch(r"\d+/\d+|–", cells[4]), line
        assert cells[6].strip("* ") in VERDICTS
        for other in cells[7:]:
            assert all(verdict in VERDICTS for verdict in other.strip().split(" / ")), line
    for record in records:
        assert text.count(f"\n## {record['study']}: {record['figure']}\n") == 1
        assert record["verdict"] in text and record["claim"] in text


def _summaries(folder) -> dict:
    return {path: path.read_bytes() for path in sorted(folder.rglob("summary.md"))}


def test_summaries_are_rebuilt_byte_for_byte_from_the_folder(suite):
    folder = suite[0]
    written = _summaries(folder)
    assert len(written) == len(suite[1]) + 1
    assert write_paper_summaries(folder) == [folder / name / "summary.md" for name in load_study("paper").studies] + [
        folder / "summary.md"
    ]
    assert _summaries(folder) == written
    assert write_paper_summaries(folder / "paper-fig9") == [folder / "paper-fig9" / "summary.md"]
    assert _summaries(folder) == written


def _pngs(folder) -> dict:
    return {path.relative_to(folder): path.read_bytes() for path in sorted(folder.rglob("*.png"))}


def test_report_and_plot_rebuild_a_paper_folder_from_its_files(suite, tmp_path, workbench_main):
    """The whole folder rebuilt by the real commands (a process that ran no study), one study's
    folder by the commands in-process."""
    shutil.copytree(suite[0], tmp_path / "paper")
    folder = tmp_path / "paper"
    written, figures = _summaries(folder), _pngs(folder)
    for study in folder.iterdir():
        if study.is_dir():
            shutil.rmtree(study / "figures")
    for command, target in (
        ("report", folder),
        ("plot", folder),
        ("report", folder / "paper-fig9"),
        ("plot", folder / "paper-fig11-12"),
    ):
        if target == folder:
            out = subprocess.run(
                [sys.executable, "-m", "workbench", command, str(target)], capture_output=True, text=True, timeout=300
            )
        else:
            out = workbench_main(command, str(target))
        assert out.returncode == 0 and not out.stderr, out.stderr
        lines = {"report": len(_summaries(target)), "plot": len(paper_folders(target))}[command]
        assert len(out.stdout.splitlines()) == lines
    assert out.stdout == f"paper-fig11-12: 2 figure files in {folder / 'paper-fig11-12' / 'figures'}\n"
    assert _summaries(folder) == written
    assert _pngs(folder) == figures
    assert len(figures) == sum(name.endswith(".png") for record in suite[1] for name in record["figures"]) >= 11


def test_plot_on_a_study_without_figure_data_says_how_to_draw_it(suite, tmp_path, capsys):
    shutil.copytree(suite[0] / "paper-toy", tmp_path / "paper-toy")
    (tmp_path / "paper-toy" / "figure_data.npz").unlink()
    assert main(["plot", str(tmp_path)]) == 0
    assert capsys.readouterr().out == (
        f"paper-toy: no figure data this version can draw (a failed run, or another "
        f"version's); redraw by running it again: workbench run paper-toy --fresh "
        f"--out {tmp_path}\n"
    )


def test_a_summary_names_the_machine_the_study_ran_on(suite, tmp_path):
    shutil.copytree(suite[0] / "paper-toy", tmp_path / "paper-toy")
    finding = tmp_path / "paper-toy" / "finding.json"
    record = json.loads(finding.read_text())
    assert set(record["environment"]) == {"date", "cpu", "python", "packages", "commit"}
    assert describe(record["environment"]) in (tmp_path / "paper-toy" / "summary.md").read_text()
    record["environment"]["cpu"] = "a machine elsewhere (64 cores)"
    finding.write_text(json.dumps(record))
    write_paper_summaries(tmp_path)
    assert "a machine elsewhere (64 cores)" in (tmp_path / "paper-toy" / "summary.md").read_text()
    assert "a machine elsewhere (64 cores)" in (tmp_path / "summary.md").read_text()


def test_a_folder_without_a_paper_study_is_an_error(tmp_path):
    with pytest.raises(WorkbenchError, match="no finding.json"):
        write_paper_summaries(tmp_path)


def test_median_seed_is_the_lower_middle_finite_value_ties_to_the_lowest():
    assert median_seed([3.0, 1.0, 2.0]) == 2
    assert median_seed([4.0, np.nan, 1.0, 3.0, 2.0]) == 4  # finite 4, 1, 3, 2: lower middle 2
    assert median_seed([np.nan, 5.0, 5.0, 5.0]) == 1
    assert median_seed([2.0, 1.0, 1.0, 2.0]) == 1
    assert median_seed([np.nan, np.nan]) is None
    assert shown_seed([np.nan, 0.5, 0.1], [7, 8, 9], "d") == (2, "seed 9, nearest the median of d (0.1; median 0.3)")
    assert shown_seed([np.nan], [7], "d") == (0, "seed 7: no seed has a value of d")


def test_measure_quartiles_and_text():
    m = Measure.of("x", [1.0, 2.0, 3.0, 4.0, np.nan])
    assert m.quartiles() == pytest.approx(tuple(np.percentile([1, 2, 3, 4], [50, 25, 75])))
    assert m.text().endswith("(4 of 5 seeds)")
    assert Measure.share("ok", [True, False, True]).text() == "2 of 3 seeds"
    assert Measure.of("none", [np.nan]).text() == "none of 1 seeds"


def _variants(record: dict) -> dict[str, dict]:
    """A record's sensitivity table by role (``alpha / 3``, ``alpha``, ``3 alpha``, ``off-paper``)."""
    return {v["role"]: v for v in record["variants"]}


def test_toy_is_judged_by_trajopt_the_network_beside_it_nearer_with_momentum(findings):
    record, rows = findings("paper-toy")
    assert record["measures"][0]["optimum"] < 1e-6 and record["verdict_level"] == "supported"
    assert record["kind"] == "optimum" and record["learned"] is None
    variants = _variants(record)
    assert {v["verdict"] for v in variants.values()} == {"supported"}  # the optimum's verdict: no alpha in it
    # Steepest descent stops at tolerance with lambda (proportional to the error) faded: the recall
    # is satisfied but about 0.05 from the smoothest pair; momentum 0.9 (off-paper) comes nearer.
    assert rows["satisfied"].all() and rows["distance_to_paper"].min() > 0.01
    near = float(variants["off-paper"]["figure"].split()[1])
    assert near < rows["distance_to_paper"].median()


def test_fig9_trials_to_tolerance_on_the_learned_seeds_against_tolerance(findings):
    record, rows = findings("paper-fig9")
    learned = rows[rows.learned]
    assert record["learned"]["learned"] == len(learned) >= 2
    # a looser tolerance is reached no later; every learned seed reaches all three
    loose, middle, tight = (learned[f"trials_to_{tol}"] for tol in ("0.05", "0.02", "0.01"))
    assert (loose <= middle).all() and (middle <= tight).all()
    assert record["numbers"]["median trials to 0.01"] == tight.median()
    assert rows[~rows.learned]["trials_to_0.01"].isna().all()
    # steepest descent at the calibrated alpha is slower than the paper's 77; at 3 alpha it diverges
    assert record["numbers"]["median trials to 0.01"] > 77 and record["verdict_level"] != "supported"
    variants = _variants(record)
    assert variants["3 alpha"]["learned"] == 0 and variants["3 alpha"]["verdict"] == "not testable under this protocol"
    smoothness = next(m for m in record["measures"] if m["name"].startswith("smoothness"))
    assert smoothness["optimum"] < learned["smoothness"].min()  # trajopt's optimum is smoother


def _median_rule(at_most: float) -> Reading:
    return Reading(f"median <= {at_most}", lambda n: "supported" if n["median"] <= at_most else "not supported")


RULE = Rule(_median_rule(2.0), stricter=_median_rule(1.0), looser=_median_rule(4.0))


def _finding(seeds, quick):
    return Finding(
        [Measure.of("seed sum", [sum(seeds)])],
        "ok",
        "ok",
        pd.DataFrame({"seed": seeds}),
        {"seeds": np.array(seeds)},
        numbers={"median": 1.0},
    )


def _broken(seeds, quick):
    raise RuntimeError("the simulation broke")


def _draw_seeds(data, figures):
    """A figure of the probe's one array."""
    figure = Figure()
    figure.subplots().plot(data["seeds"])
    return save_figure(figure, figures / "seeds")


def test_a_done_study_is_skipped_and_other_seeds_recompute(tmp_path):
    calls = []
    study = PaperStudy(
        "probe",
        "Fig. 0",
        "a claim",
        "claim",
        "a measure",
        lambda s, q: calls.append(len(s)) or _finding(s, q),
        _draw_seeds,
        RULE,
        seeds=2,
    )
    first = run_paper_study(study, tmp_path)
    again = run_paper_study(study, tmp_path)
    assert calls == [2] and again["skipped"] and first["measures"] == again["measures"]
    run_paper_study(study, tmp_path, seeds=3)
    assert calls == [2, 3]
    assert json.loads((tmp_path / "finding.json").read_text())["seeds"] == 3


def test_a_rule_written_before_the_run_gives_the_verdict_and_its_sensitivity(tmp_path):
    def measured(seeds, quick):
        return Finding(
            [Measure.of("d", [1.5, 1.5])],
            "median 1.5",
            "median 1.5",
            pd.DataFrame({"seed": seeds}),
            {"seeds": np.array(seeds)},
            numbers={"median": 1.5},
            ablations=pd.DataFrame({"condition": ["paper", "ours"], "median": [1.5, 0.5]}),
            params={"learner": {"momentum": 0.0}},
        )

    study = PaperStudy("probe", "Fig. 0", "a claim", "claim", "a measure", measured, _draw_seeds, seeds=2, rule=RULE)
    record = run_paper_study(study, tmp_path)
    assert record["verdict_level"] == "supported"  # 1.5 <= 2
    assert record["sensitivity"] == {"stricter": "not supported", "looser": "supported"}
    assert record["rule"]["reading"] == "median <= 2.0" and record["params"] == {"learner": {"momentum": 0.0}}
    summary = (tmp_path / "summary.md").read_text()
    assert f"**Reading (stated before the run; {CLAIM_KINDS['typical']}):** median <= 2.0" in summary
    assert "under a stricter reading (median <= 1.0): not supported" in summary
    assert "| condition | median |" in summary and "| ours | 0.5 |" in summary
    assert pd.read_csv(tmp_path / "ablations.csv")["median"].tolist() == [1.5, 0.5]
    with pytest.raises(ValueError, match="one of"):
        Reading("r", lambda n: "maybe").judge({})


def test_a_failing_study_is_a_failed_line_and_the_others_run(tmp_path):
    good = PaperStudy("good", "Fig. 1", "claim one", "one", "m", _finding, _draw_seeds, RULE, seeds=2)
    bad = PaperStudy("bad", "Fig. 2", "claim two", "two", "m", _broken, _draw_seeds, RULE, seeds=2)
    records = run_suite([bad, good], tmp_path, quiet=True)
    assert [r["status"] for r in records] == ["failed", "done"]
    assert "the simulation broke" in records[0]["verdict"]
    table = (tmp_path / "summary.md").read_text()
    assert "**failed**" in table and "**supported**" in table and "claim two" in table
    assert json.loads((tmp_path / "bad" / "finding.json").read_text())["status"] == "failed"
    written = _summaries(tmp_path)
    write_paper_summaries(tmp_path)
    assert _summaries(tmp_path) == written and (tmp_path / "bad" / "summary.md") in written


@pytest.mark.slow  # about 12 s quiet: a paper study run by the command
def test_cli_runs_one_paper_study_and_rejects_grid_options(tmp_path, capsys):
    assert main(["run", "paper-toy", "--quick", "--seeds", "2", "--quiet", "--out", str(tmp_path)]) == 0
    assert "paper-toy" in capsys.readouterr().out and (tmp_path / "paper-toy" / "summary.md").exists()
    assert main(["run", "paper-toy", "--tasks", "line-a", "--out", str(tmp_path)]) == 2
    assert "--tasks does not apply" in capsys.readouterr().err
    assert main(["run", "compare", "--quick", "--out", str(tmp_path / "c")]) == 2


def test_every_paper_study_is_in_the_suite():
    suite = load_study("paper")
    names = {n for n in study_names() if isinstance(load_study(n), PaperStudy)}
    assert set(suite.studies) == names


def test_the_same_seeds_give_the_same_rows(paper_run, tmp_path):
    """paper-fig13 run again (here, in this process) gives the rows, measures and verdict of the
    test run's first run of it (perhaps in another process)."""
    study = load_study("paper-fig13")
    first = paper_run.study(study.name)[1]
    run_paper_study(study, tmp_path, seeds=SEEDS, quick=True)
    pd.testing.assert_frame_equal(pd.read_csv(tmp_path / "results.csv"), pd.read_csv(first / "results.csv"))
    again, before = (json.loads((folder / "finding.json").read_text()) for folder in (tmp_path, first))
    assert again["measures"] == before["measures"] and again["verdict"] == before["verdict"]
