"""Fixtures several test modules share: the paper studies at reduced size, run once per test run;
the command line run in-process; a registry restored after a test that loads plugins."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from shared import PaperRun, Ran, isolated_plugins, main_in_process

# One OpenMP thread per test process, set before any test imports Torch (nothing above does), as
# a study's workers hold Torch to one: pytest-xdist runs a process per core, and Torch's own
# threads beside them spin against each other (a refit test took 30 s instead of 1.3 beside two
# CPU-bound processes). The learner's tiny operations take no parallel path, so no number changes.
os.environ.setdefault("OMP_NUM_THREADS", "1")


@pytest.hookimpl(tryfirst=True)
def pytest_cmdline_main(config: pytest.Config) -> None:
    """Every core by default when pytest-xdist is loaded: ``-n auto --maxprocesses=4 --dist
    loadgroup`` unless the command line gave ``-n`` (``-n 0``: this process); nothing without
    pytest-xdist (``-p no:xdist``), whose options then do not exist. Before xdist's own hook, which
    turns these options into workers. A worker parses the command line again, without what this
    hook set, so it is told (:func:`pytest_configure_node`) to send its tests' groups: without
    that, the controller saw no ``xdist_group`` and spread a group's tests over the workers, each
    of which then built the group's shared fixture again (found 2026-12-24: ``small_run`` twice,
    about 10 s of a worker on two quiet cores)."""
    if hasattr(config, "workerinput"):
        if config.workerinput.get("edof_loadgroup"):
            config.option.loadgroup = True  # what xdist's worker reads to send the groups
        return
    if not config.pluginmanager.hasplugin("xdist"):
        return
    if config.option.numprocesses is None:
        config.option.numprocesses = "auto"
        if config.option.maxprocesses is None:
            config.option.maxprocesses = 4
        if config.option.dist == "no":
            config.option.dist = "loadgroup"


@pytest.hookimpl(optionalhook=True)  # pytest-xdist's hook: absent with -p no:xdist
def pytest_configure_node(node) -> None:
    """Tell each worker whether the tests are sent by group (``--dist loadgroup``), which its own
    parse of the command line does not know when :func:`pytest_cmdline_main` chose it."""
    node.workerinput["edof_loadgroup"] = node.config.option.dist == "loadgroup"


@pytest.fixture(scope="session")
def run_folder(tmp_path_factory) -> Path:
    """A folder shared by every worker of this test run: the run's temporary folder under
    pytest-xdist (each worker's own is below it), this process's without it."""
    base = tmp_path_factory.getbasetemp()
    return base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base


@pytest.fixture(scope="session")
def paper_run(run_folder) -> PaperRun:
    """The paper studies at reduced size, each run once in this test run (:class:`PaperRun`)."""
    folder, locks = run_folder / "paper-studies", run_folder / "paper-studies.locks"
    folder.mkdir(exist_ok=True)
    locks.mkdir(exist_ok=True)
    return PaperRun(folder, locks)


@pytest.fixture
def isolated_registry(monkeypatch):
    """The method registry and the list of loaded plugins restored after the test: a test that
    loads a plugin file in-process does not register its methods for the tests after it, nor make
    later studies' workers load the file."""
    with isolated_plugins(monkeypatch):
        yield


@pytest.fixture
def workbench_main(capfd, monkeypatch):
    """``workbench ARGS`` run in-process, ``cwd`` its working folder: its exit status and what it
    wrote to file descriptors 1 and 2 (C libraries' writes included), as a :class:`shared.Ran`.
    Each call starts from the registry and plugins of before the test, as each real command starts
    afresh. For the tests that are not about the process boundary; those about the process itself
    (the real command's exit status, signals, a closed pipe) run it as a subprocess."""

    def run(*args: str, cwd: str | Path | None = None) -> Ran:
        capfd.readouterr()
        with monkeypatch.context() as patch, isolated_plugins(patch):
            if cwd is not None:
                patch.chdir(cwd)
            status = main_in_process(list(args))
        out, err = capfd.readouterr()
        return Ran(status, out, err)

    return run


FIRST = (
    # the two that need the whole paper suite: on two workers, each computes half of its studies
    "test_paper_reproductions.py::test_every_study_runs_and_writes_its_folder",
    "test_paper_reproductions.py::test_the_suite_summary_is_a_short_table_then_a_section_per_study",
    "test_study.py::test_every_method_gives_the_same_rows_on_one_worker_two_workers_and_a_resume",
    "test_study.py::test_failures_and_hangs_become_the_same_rows_beside_three_cpu_bound_processes",
    "test_store.py::test_ctrl_c_keeps_the_rows_in_one_line_ends_the_workers_and_a_rerun_resumes",
    "test_dask_pool.py::test_a_hanging_cell_on_dask_gives_the_rows_of_the_local_pool",
    "test_paper_reproductions.py::test_report_and_plot_rebuild_a_paper_folder_from_its_files",
    "test_cli.py::test_every_help_shows_examples_and_each_one_works",
    "test_store.py::test_three_runs_at_once_on_one_folder_lose_and_double_nothing",
    "test_study.py::test_failures_and_hangs_become_failed_rows_and_the_study_completes",
    "test_store.py::test_a_killed_run_resumes_to_the_same_rows",
    "test_study.py::test_one_worker_two_workers_and_dask_give_the_same_result_columns",
    "test_study.py::test_plot_and_report_rebuild_from_the_csvs_alone",
    "test_pool.py::test_a_slow_start_up_is_not_counted_in_the_time_limit",
    "test_pool.py::test_a_start_up_that_hangs_gives_failed_rows_at_the_start_up_limit",
    "test_study.py::test_a_study_end_to_end",
    "test_study.py::test_a_rebuilt_summary_and_figures_are_byte_identical_to_the_runs",
)
"""The slowest tests (by ``--durations``), slowest first: run before the others so that the quick
ones fill the workers in at the end (under pytest-xdist the next test goes to the next free
worker). Only the order changes; a test not named here keeps its place after them."""


@pytest.hookimpl(tryfirst=True)  # before ``-m`` deselects by the marks
def pytest_collection_modifyitems(items) -> None:
    """Every test that needs the paper studies (``paper_run``, perhaps through another fixture)
    marked ``slow``: the suite at reduced size costs about 100 s of CPU on two quiet cores, more
    than the whole default run may take; ``.ci/run``'s ``python -m pytest -m slow`` runs them.
    Then the slowest first (:data:`FIRST`)."""
    for item in items:
        if "paper_run" in getattr(item, "fixturenames", ()):
            item.add_marker(pytest.mark.slow)
    rank = {name: place for place, name in enumerate(FIRST)}
    items.sort(key=lambda item: rank.get(item.nodeid.removeprefix("tests/").split("[")[0], len(FIRST)))
