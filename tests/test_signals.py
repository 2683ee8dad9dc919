"""SIGTERM during ``workbench run`` (what ``timeout`` and batch schedulers send) stops the run as
Ctrl-C does: the rows stored and exported, the workers ended quietly, one line
(``workbench: interrupted; N of M rows kept in DIR; rerun to resume``) and exit status 143
(128 + 15; Ctrl-C's is 130), on local workers and on a Dask LocalCluster.

The quick tests run the command in this process with an executor that computes in it and sends
the signal itself; the slow ones run the real command in its own process group and signal it
once its first rows are in the store, as ``timeout`` does (the whole group) and as a scheduler
or ``kill PID`` does (the command's process alone)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterable, Iterator
from pathlib import Path

import pytest
from shared import default_signals, group_processes, wait_for_rows

from workbench.interface.registry import load_plugin
from workbench.running import study_runner
from workbench.running.pool import compute
from workbench.store.results_io import KEY, read_table, stored_rows

load_plugin("study_methods")  # the test methods, in this process (as the other test modules load them)
TESTS = os.path.dirname(__file__)
PLUGIN = os.path.join(TESTS, "study_methods.py")


class Unhandled(Exception):
    """What a signal the command did not handle raises in this test process (instead of ending it)."""


@pytest.fixture
def signals_caught():
    """SIGTERM raises :class:`Unhandled` unless the code under test handles it, so that a defect
    fails the test instead of killing the test run; SIGINT raises KeyboardInterrupt, as in a plain
    ``python`` (a background job's inherits SIGINT ignored). Both restored after the test."""

    def unhandled(number: int, frame: object) -> None:
        raise Unhandled(signal.Signals(number).name)

    previous = {
        signal.SIGTERM: signal.signal(signal.SIGTERM, unhandled),
        signal.SIGINT: signal.signal(signal.SIGINT, signal.default_int_handler),
    }
    yield unhandled
    for number, handler in previous.items():
        signal.signal(number, handler)


class SignalledPool:
    """An executor that computes each work item in this process and, after the first one, sends
    this process ``number``, then waits for it to act; a SIGTERM it sends again as it closes, while
    the run stops (a second SIGTERM must not cut the stop short)."""

    def __init__(self, number: int) -> None:
        self.number = number

    def __call__(self, *args, **kwargs) -> SignalledPool:  # the constructor run_study calls
        return self

    def __enter__(self) -> SignalledPool:
        return self

    def __exit__(self, *exc_info) -> None:
        if self.number == signal.SIGTERM:  # as a LocalCluster closes, after the rows are exported
            os.kill(os.getpid(), self.number)

    def run(self, items: Iterable[tuple]) -> Iterator:
        yield from compute(next(iter(items)))
        os.kill(os.getpid(), self.number)
        time.sleep(60)  # the signal's handler raises meanwhile
        raise AssertionError("the signal did not stop the run")


@pytest.mark.parametrize("number, status", [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_sigterm_stops_a_run_as_ctrl_c_does_one_line_the_csv_and_its_status(
    workbench_main, monkeypatch, tmp_path, signals_caught, number, status
):
    monkeypatch.setattr(study_runner, "LocalPool", SignalledPool(number))
    folder = tmp_path / "stopped"
    ran = workbench_main(
        *("run", "compare", "--out", str(folder), "--tasks", "line-a"),
        *("--methods", "test-center", "--seeds", "3", "--quiet"),
    )
    assert ran.returncode == status, ran.stderr
    assert ran.stderr == f"workbench: interrupted; 1 of 3 rows kept in {folder}; rerun to resume\n"
    assert len(read_table(folder, "results.csv")) == stored_rows(folder) == 1
    assert signal.getsignal(signal.SIGTERM) is signals_caught  # the command's handler is gone


# --- the real command, signalled from outside ------------------------------------------------------

GRID = ("--tasks", "line-a,cyclic-square", "--methods", "test-slow,pseudoinverse", "--seeds", "3", "--workers", "2")
"""12 rows, half of them two seconds each: a run slow enough to be signalled part-way."""


def _command(folder: Path, *options: str) -> list[str]:
    return [
        sys.executable,
        "-m",
        "workbench",
        "--load",
        PLUGIN,
        "run",
        "compare",
        "--out",
        str(folder),
        *GRID,
        *options,
    ]


@pytest.mark.slow  # 20-35 s each on a loaded machine: a real command signalled, then run again to its end
@pytest.mark.parametrize(
    "executor, number, target",
    [
        ("local", signal.SIGTERM, "group"),  # what timeout(1) does
        ("local", signal.SIGTERM, "command"),  # kill PID, or a scheduler that signals each process
        ("dask", signal.SIGTERM, "group"),
        ("dask", signal.SIGINT, "group"),  # Ctrl-C: Dask's workers printed their tracebacks
    ],
)
def test_sigterm_to_a_real_run_keeps_its_rows_in_one_line_ends_every_worker_and_a_rerun_resumes(
    tmp_path, executor, number, target
):
    if executor == "dask":
        pytest.importorskip("distributed", reason="the dask extra is not installed")
    options = ("--quiet", *(("--dask", "local") if executor == "dask" else ()))
    folder = tmp_path / "terminated"
    process = subprocess.Popen(
        _command(folder, *options),
        start_new_session=True,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=default_signals,
    )
    wait_for_rows(folder, process, 2)
    assert process.poll() is None, process.communicate()
    (os.killpg if target == "group" else os.kill)(process.pid, number)
    out, err = process.communicate(timeout=300)
    assert process.returncode == 128 + number, err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    assert err.startswith("workbench: interrupted; ")
    assert err.endswith(f" of 12 rows kept in {folder}; rerun to resume\n")
    kept = int(err.split("interrupted; ")[1].split(" of ")[0])
    assert kept == stored_rows(folder) >= 2 and len(read_table(folder, "results.csv")) == kept
    deadline = time.monotonic() + 30
    while group_processes(process.pid) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not group_processes(process.pid)  # no worker left behind
    resumed = subprocess.run(_command(folder, "--quiet"), capture_output=True, text=True, timeout=600)
    assert resumed.returncode == 0, resumed.stderr
    assert f"({12 - kept} computed, {kept} already there, 0 failed)" in resumed.stdout
    results = read_table(folder, "results.csv")
    assert len(results) == 12 and not results.duplicated(list(KEY)).any()
    assert (results["status"] != "failed").all(), results["message"].tolist()


@pytest.mark.slow  # 20-60 s: the paper suite at reduced size until its first study is done
@pytest.mark.parametrize(
    "target, number", [("group", signal.SIGTERM), ("alone", signal.SIGTERM), ("group", signal.SIGINT)]
)
def test_a_signalled_paper_suite_keeps_its_finished_studies_in_one_line_and_ends_its_workers(tmp_path, target, number):
    """The paper suite's processes run whole studies: on SIGTERM (or Ctrl-C) it ends them at once,
    keeps the studies that finished (each its own folder, which a rerun keeps), and says so in
    one line with status 143 (130)."""
    folder = tmp_path / "paper"
    command = [sys.executable, "-m", "workbench", "run", "paper", "--quick", "--seeds", "1"]
    process = subprocess.Popen(
        [*command, "--out", str(folder), "--workers", "2", "--quiet"],
        start_new_session=True,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=default_signals,
    )
    deadline = time.monotonic() + 600
    while not list(folder.glob("*/finding.json")) and process.poll() is None and time.monotonic() < deadline:
        time.sleep(0.2)
    assert process.poll() is None, process.communicate()
    (os.killpg if target == "group" else os.kill)(process.pid, number)
    out, err = process.communicate(timeout=300)
    assert process.returncode == 128 + number, err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    kept = int(err.removeprefix("workbench: interrupted; ").split(" of ")[0])
    assert err == f"workbench: interrupted; {kept} of 11 paper studies kept in {folder}; rerun to run the others\n"
    assert kept == len(list(folder.glob("*/finding.json"))) >= 1
    deadline = time.monotonic() + 30
    while group_processes(process.pid) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not group_processes(process.pid)  # no study's process left behind
