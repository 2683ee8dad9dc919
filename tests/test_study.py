"""The study runner: end to end, resumed after a kill, failures kept, the same rows on Dask."""

from __future__ import annotations

import shutil
import subprocess
import sys
from functools import partial

import pandas as pd
import pytest

from workbench.errors import UnknownNameError, WorkbenchError
from workbench.interface.registry import load_plugin
from workbench.reports.figures import draw_figures
from workbench.reports.summary import write_reports, write_summary
from workbench.running.study import MethodSpec, Study
from workbench.running.study_runner import run_study, select_methods
from workbench.store.columns import RESULT_COLUMNS, TIME_COLUMNS
from workbench.store.results_io import TABLES, read_table

load_plugin("study_methods")

SMALL = Study(
    name="small",
    description="two tasks, two real methods",
    tasks=("line-a", "toy-linear"),
    methods=(MethodSpec("pseudoinverse"), MethodSpec("trajopt", {"starts": 2}, "trajopt-2")),
    seeds=2,
)


SMALL_RUN = pytest.mark.xdist_group("small-study")
"""On the pytest-xdist worker that runs the tests of :func:`small_run`: it runs once there."""


def comparable(folder) -> pd.DataFrame:
    """The result columns that must not depend on how the rows were run (all but time)."""
    return read_table(folder, "results.csv").drop(columns=list(TIME_COLUMNS)).reset_index(drop=True)


@pytest.fixture(scope="session")
def small_run(tmp_path_factory):
    """SMALL run once a process (one worker, its summary and figures written): its folder, which
    the tests read or copy and never change, and what :func:`run_study` returned."""
    folder = tmp_path_factory.mktemp("small")
    done = run_study(SMALL, folder, quiet=True, reports=partial(write_reports, figures=SMALL.figures))
    return folder, done


def copied(folder, target):
    """A copy of a study's folder at ``target``."""
    shutil.copytree(folder, target)
    return target


@SMALL_RUN
def test_a_study_end_to_end(small_run, tmp_path):
    folder, done = small_run
    assert (done.total, done.computed, done.failed) == (8, 8, 0)
    results = read_table(folder, "results.csv")
    assert tuple(results.columns) == TABLES["results"][0] == (*RESULT_COLUMNS, "history_rows", "trajectory_rows")
    assert set(results["label"]) == {"pseudoinverse", "trajopt-2"}
    assert results["satisfied"].all()
    assert not results.duplicated(["task", "method", "param_hash", "seed"]).any()
    trajectories = read_table(folder, "trajectories.csv")
    assert len(trajectories) == 2 * 2 * (5 + 2)  # methods x seeds x (line-a + toy-linear steps)
    assert len(read_table(folder, "histories.csv")) > 8
    summary = (folder / "summary.md").read_text()
    assert "## line-a" in summary and "## toy-linear" in summary and "| trajopt-2 | 2/2 |" in summary
    figures = {p.relative_to(folder / "figures").as_posix() for p in (folder / "figures").rglob("*.*")}
    assert {"comparison.png", "comparison.svg", "convergence/line-a.png", "postures/toy-linear.svg"} <= figures
    resumed = copied(folder, tmp_path / "resumed")
    again = run_study(SMALL, resumed, quiet=True)
    assert (again.computed, again.skipped) == (0, 8)
    pd.testing.assert_frame_equal(comparable(resumed), results.drop(columns=list(TIME_COLUMNS)))


def run_misbehaving_study(folder) -> None:
    """Raisers, hangs past the 3 s time limit and real rows on two workers: each becomes its row."""
    study = Study(
        "misbehaving",
        "",
        tasks=("line-a",),
        seeds=2,
        methods=(
            MethodSpec("test-raiser"),
            MethodSpec("test-center", {"delay": 30.0}, "hang"),
            MethodSpec("pseudoinverse"),
        ),
    )
    done = run_study(study, folder, quiet=True, time_limit=3.0, workers=2, reports=write_summary)
    results = read_table(folder, "results.csv").set_index(["label", "seed"])
    assert done.failed == 4 and len(results) == 6
    assert results.loc[("test-raiser", 1), "message"].startswith("RuntimeError: boom on line-a with seed 1")
    assert "time limit of 3 s" in results.loc[("hang", 0), "message"]  # stopped: unstopped, it would be a row
    assert (results.loc["pseudoinverse", "status"] == "satisfied").all()
    assert "Failed rows:" in (folder / "summary.md").read_text()


@pytest.mark.slow  # 7.8 s quiet (hangs past a 3 s bound); test_pool's hang and death tests are the quick ones
def test_failures_and_hangs_become_failed_rows_and_the_study_completes(tmp_path):
    run_misbehaving_study(tmp_path)


@pytest.mark.slow  # 25-35 s on two quiet cores, and takes both while it runs
def test_failures_and_hangs_become_the_same_rows_beside_three_cpu_bound_processes(tmp_path):
    """Under load a worker's start-up (its imports) takes longer than the time limit; the limit
    counts from when the worker starts a row, so only the hangs are stopped."""
    hogs = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(3)]
    try:
        run_misbehaving_study(tmp_path)
    finally:
        for hog in hogs:
            hog.kill()
            hog.wait()


@pytest.mark.slow  # about 20 s quiet: SMALL twice more, on two workers and on a Dask LocalCluster
@SMALL_RUN
def test_one_worker_two_workers_and_dask_give_the_same_result_columns(small_run, tmp_path):
    pytest.importorskip("distributed", reason="the dask extra is not installed")
    one = small_run[0]
    run_study(SMALL, tmp_path / "two", quiet=True, workers=2)
    run_study(SMALL, tmp_path / "dask", quiet=True, dask="local", workers=2)
    pd.testing.assert_frame_equal(comparable(tmp_path / "two"), comparable(one))
    pd.testing.assert_frame_equal(comparable(tmp_path / "dask"), comparable(one))


@SMALL_RUN
def test_plot_and_report_rebuild_from_the_csvs_alone(small_run, tmp_path, workbench_main):
    folder = copied(small_run[0], tmp_path / "copy")
    (folder / "summary.md").unlink()
    shutil.rmtree(folder / "figures")
    printed = {}
    for command in ("report", "plot"):
        out = workbench_main(command, str(folder))
        assert out.returncode == 0, out.stderr
        printed[command] = out.stdout
    assert printed["report"] == (
        f"wrote {folder / 'summary.md'}\nwrote the CSV exports of {folder / 'results.sqlite'}\n"
    )
    assert printed["plot"].endswith(f"figure files in {folder / 'figures'}\n")
    assert "## line-a" in (folder / "summary.md").read_text()
    assert (folder / "figures" / "postures" / "line-a.png").stat().st_size > 10_000
    missing = workbench_main("plot", str(tmp_path / "nothing"))
    assert missing.returncode == 2 and "nothing" in missing.stderr and "Traceback" not in missing.stderr


@SMALL_RUN
def test_a_rebuilt_summary_and_figures_are_byte_identical_to_the_runs(small_run, tmp_path):
    """The summary and figures are functions of the folder's files alone: the run's machine and
    commit come from runs.jsonl, not from the process that rebuilds them (here a copy of the
    folder, in a process that may not have run it)."""
    folder = copied(small_run[0], tmp_path / "copy")
    written = {path: path.read_bytes() for path in [folder / "summary.md", *(folder / "figures").rglob("*.*")]}
    (folder / "summary.md").unlink()
    write_summary(folder)
    draw_figures(folder)
    assert {path: path.read_bytes() for path in written} == written


@pytest.mark.slow  # 60-80 s on two quiet cores: every method (the learners' training) five times
def test_every_method_gives_the_same_rows_on_one_worker_two_workers_and_a_resume(tmp_path):
    """Reproducibility of every registered method (not only the fast ones) wherever it ran."""
    from workbench import available

    study = Study(
        "every",
        "",
        tasks=("line-a",),
        seeds=2,
        methods=tuple(MethodSpec(m) for m in available() if not m.startswith("test-")),
    )
    run_study(study, tmp_path / "one", quiet=True, workers=1)
    run_study(study, tmp_path / "two", quiet=True, workers=2)
    partial = tmp_path / "resumed"
    run_study(study, partial, quiet=True, seeds=1)  # half the grid, then the rest
    run_study(study, partial, quiet=True)
    reference = comparable(tmp_path / "one")
    assert len(reference) == 2 * len(study.methods) and reference["status"].ne("failed").all()
    pd.testing.assert_frame_equal(comparable(tmp_path / "two"), reference)
    pd.testing.assert_frame_equal(comparable(partial), reference)


def test_cells_of_a_batched_method_go_together_and_others_alone():
    from workbench.running.pool import batches
    from workbench.running.study import cells

    study = Study(
        "b",
        "",
        tasks=("line-a", "line-b"),
        seeds=3,
        methods=(MethodSpec("pseudoinverse"), MethodSpec("sequential-network")),
    )
    grid = cells(study, list(study.methods), list(study.tasks), 3)
    items = batches(grid, size=2)
    assert sorted(c.key for item in items for c in item) == sorted(c.key for c in grid)  # each once
    learner = [item for item in items if item[0].method == "sequential-network"]
    assert [len(item) for item in learner] == [2, 2, 1, 1]  # 3 seeds per task, at most 2 a batch
    assert all(len({(c.task, c.param_hash) for c in item}) == 1 for item in learner)
    assert all(len(item) == 1 for item in items if item[0].method == "pseudoinverse")


VARIANTS = Study(
    "variants",
    "every registered method, two of them twice",
    tasks=("toy-linear",),
    seeds=1,
    figures=(),
    overrides={"pseudoinverse": {"damping": 0.01}},
    variants={
        "pseudoinverse": (MethodSpec("pseudoinverse", {"damping": 0.1}, "pseudoinverse-0.1"),),
        "test-declared": (MethodSpec("test-declared", {"delay": 0.001}, "declared-1ms"),),
    },
)


def test_a_method_runs_beside_its_variants_in_a_study_that_lists_no_methods():
    every = [spec.name for spec in select_methods(VARIANTS, None)]
    assert every.index("pseudoinverse-0.1") == every.index("pseudoinverse") + 1  # its own spec, then its variants
    assert every.index("declared-1ms") == every.index("test-declared") + 1
    chosen = select_methods(VARIANTS, ["pseudoinverse-0.1", "trajopt"])
    assert [spec.name for spec in chosen] == ["pseudoinverse-0.1", "trajopt"]  # a label selects just its variant
    assert [spec.name for spec in select_methods(VARIANTS, ["pseudoinverse"])] == ["pseudoinverse", "pseudoinverse-0.1"]
    with pytest.raises(UnknownNameError, match="unknown method 'bogus'; available: .*; variants of study 'variants': "):
        select_methods(VARIANTS, ["bogus"])


def test_a_variants_rows_summary_and_known_failures_are_its_labels(tmp_path):
    """A study run of a method's own spec and a variant of it: rows, leaderboard and task table per
    label, and each row's known_failure that of its own parameters."""
    done = run_study(VARIANTS, tmp_path, methods=["pseudoinverse", "test-declared"], quiet=True, reports=write_summary)
    assert (done.total, done.failed) == (4, 0)
    rows = read_table(tmp_path, "results.csv").set_index("label")
    assert sorted(rows.index) == ["declared-1ms", "pseudoinverse", "pseudoinverse-0.1", "test-declared"]
    assert rows.loc["pseudoinverse", "param_hash"] != rows.loc["pseudoinverse-0.1", "param_hash"]
    assert '"damping": 0.1' in rows.loc["pseudoinverse-0.1", "params"]
    assert rows.loc["declared-1ms", "known_failure"] == "failed: declared for a delay of 1 ms"
    assert rows.loc["test-declared", "known_failure"] == ""  # its default delay, 0, declares none
    summary = (tmp_path / "summary.md").read_text()
    for label in ("pseudoinverse", "pseudoinverse-0.1"):
        assert f"\n| {label} | 1/1 (100%) |" in summary  # the leaderboard
        assert f"\n| {label} | 1/1 |" in summary  # the task's table
    assert "- declared-1ms: failed: declared for a delay of 1 ms" in summary


def test_a_study_run_with_an_unknown_method_lists_the_variants(tmp_path, monkeypatch, workbench_main):
    from workbench.running import catalogue

    monkeypatch.setattr(catalogue, "load_study", lambda name: VARIANTS)
    ran = workbench_main("run", "variants", "--methods", "pseudoinverse-0.2", "--out", str(tmp_path / "out"))
    assert ran.returncode == 2 and ran.stdout == ""
    assert ran.stderr.startswith(
        "workbench: error: unknown method 'pseudoinverse-0.2' (did you mean 'pseudoinverse-0.1'?); available: "
    )
    assert ran.stderr.endswith("; variants of study 'variants': declared-1ms, pseudoinverse-0.1\n")
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize(
    "fields, words",
    [
        (
            dict(variants={"trajopt": (MethodSpec("trajopt", {"starts": 2}, "x"),)}, methods=(MethodSpec("trajopt"),)),
            "variants are for a study that lists no methods",
        ),
        (
            dict(variants={"trajopt": (MethodSpec("pseudoinverse", {}, "x"),)}),
            r"variants\['trajopt'\] must be a tuple of MethodSpecs of 'trajopt', got MethodSpec\(method='pseudo",
        ),
        (dict(variants={"trajopt": MethodSpec("trajopt", {}, "x")}), "must be a tuple of MethodSpecs of 'trajopt'"),
        (
            dict(variants={"trajopt": (MethodSpec("trajopt", {"starts": 2}, "x"), MethodSpec("trajopt", {}, "x"))}),
            "two variants are labelled 'x'",
        ),
        (
            dict(variants={"trajopt": (MethodSpec("trajopt", {"starts": 2}, "trajopt"),)}),
            "a variant of 'trajopt' is labelled 'trajopt', a method's name",
        ),
        (
            dict(
                variants={"trajopt": (MethodSpec("trajopt", {"starts": 2}, "pseudoinverse"),)},
                overrides={"pseudoinverse": {}},
            ),
            "a variant of 'trajopt' is labelled 'pseudoinverse', a method's name",
        ),
    ],
    ids=[
        "with-methods",
        "another-method",
        "not-a-tuple",
        "label-twice",
        "label-of-its-method",
        "label-of-an-overridden",
    ],
)
def test_a_study_refuses_variants_it_cannot_label(fields, words):
    with pytest.raises(WorkbenchError, match=words):
        Study("s", "d", ("toy-linear",), **fields)


def test_two_specs_of_one_label_or_of_one_parameter_set_are_refused(tmp_path):
    clash = Study(
        "s", "d", ("toy-linear",), variants={"trajopt": (MethodSpec("trajopt", {"starts": 2}, "pseudoinverse"),)}
    )
    with pytest.raises(WorkbenchError, match="two of its method specs are labelled 'pseudoinverse'"):
        select_methods(clash, None)  # a registered method's name: only the registry knows it
    listed = Study(
        "s", "d", ("toy-linear",), methods=(MethodSpec("trajopt", {}, "x"), MethodSpec("pseudoinverse", {}, "x"))
    )
    with pytest.raises(WorkbenchError, match="two of its method specs are labelled 'x'"):
        select_methods(listed, None)
    same = Study("s", "d", ("toy-linear",), variants={"trajopt": (MethodSpec("trajopt", {}, "trajopt-again"),)})
    with pytest.raises(WorkbenchError, match="'trajopt' and 'trajopt-again' run 'trajopt' with the same parameters"):
        run_study(same, tmp_path / "out", methods=["trajopt"], quiet=True)
    assert not (tmp_path / "out").exists()
