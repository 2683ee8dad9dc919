"""DaskPool's clocks and errors: a row's time limit counts from when its method starts solving on a
Dask worker, only the row past it fails (its worker restarted, the rows queued behind it still
computed), as on local processes; a scheduler that cannot be reached or an address that is not one
is a one-line error that writes nothing; a worker killed in the middle of a study costs no row."""

from __future__ import annotations

import time

import pytest

pytest.importorskip("distributed", reason="the dask extra is not installed")

import pandas as pd  # noqa: E402

from workbench.cli import main  # noqa: E402
from workbench.errors import WorkbenchError  # noqa: E402
from workbench.interface.registry import load_plugin  # noqa: E402
from workbench.running import pool  # noqa: E402
from workbench.running.pool import DaskPool, batches  # noqa: E402
from workbench.running.study import MethodSpec, Study, cells  # noqa: E402
from workbench.running.study_runner import run_study  # noqa: E402
from workbench.store.columns import TIME_COLUMNS  # noqa: E402
from workbench.store.results_io import read_table  # noqa: E402

load_plugin("study_methods")

HANGING = Study(
    "hanging",
    "one cell hangs, submitted before the quick ones",
    tasks=("line-a",),
    seeds=1,
    methods=(
        MethodSpec("test-center", {"delay": 600.0}, "hang"),
        MethodSpec("test-center"),
        MethodSpec("test-center", {"delay": 0.2}, "pause"),
        MethodSpec("test-center", {"delay": 0.1}, "pause-2"),
    ),
)
"""With one worker, the hanging cell runs first and the three others wait behind it."""

QUICK = Study("quick", "", tasks=("line-a",), seeds=1, methods=(MethodSpec("test-center"),))


@pytest.fixture(scope="module")
def scheduler():
    """The address of a LocalCluster of one single-threaded worker with a nanny, for the tests that
    use a DaskPool directly (a LocalCluster and its worker's first imports take seconds)."""
    from distributed import LocalCluster

    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        yield cluster.scheduler_address


def quick_items() -> list[tuple]:
    return batches(cells(QUICK, list(QUICK.methods), ["line-a"], 1))


def comparable(folder) -> pd.DataFrame:
    """The result columns that must not depend on how the rows were run (all but time), by key."""
    frame = read_table(folder, "results.csv").drop(columns=list(TIME_COLUMNS))
    return frame.sort_values(["task", "method", "param_hash", "seed"]).reset_index(drop=True)


@pytest.mark.slow  # about 15 s quiet: a LocalCluster and a local pool, each waiting out a hang
def test_a_hanging_cell_on_dask_gives_the_rows_of_the_local_pool(tmp_path):
    """Only the hanging cell fails, at the time limit counted from its start; the cells queued
    behind it on the one worker are computed, not failed."""
    local = run_study(HANGING, tmp_path / "local", quiet=True, time_limit=3.0, workers=1)
    start = time.monotonic()
    dask = run_study(HANGING, tmp_path / "dask", quiet=True, time_limit=3.0, workers=1, dask="local")
    assert time.monotonic() - start < 400  # the hang sleeps 600 s: its worker was freed (a bound for a loaded machine)
    assert (local.failed, dask.failed) == (1, 1)
    pd.testing.assert_frame_equal(comparable(tmp_path / "dask"), comparable(tmp_path / "local"))
    results = comparable(tmp_path / "dask").set_index("label")
    assert results.loc["hang", "status"] == "failed"
    assert results.loc["hang", "message"] == "stopped at the time limit of 3 s per row"
    assert (results.drop(index="hang")["status"] != "failed").all()


@pytest.mark.parametrize(
    "address, message",
    [
        ("tcp://127.0.0.1:1", "--dask tcp://127.0.0.1:1: no Dask scheduler could be reached there within 2 s"),
        ("garbage", "--dask expects 'local' or a Dask scheduler's address tcp://HOST:PORT"),
    ],
)
def test_a_scheduler_that_cannot_be_reached_is_one_line_and_writes_nothing(
    tmp_path, capsys, monkeypatch, address, message
):
    monkeypatch.setattr(pool, "CONNECT_TIMEOUT", 2.0)
    folder = tmp_path / "x"
    start = time.monotonic()
    status = main(
        [
            "run",
            "compare",
            "--out",
            str(folder),
            "--tasks",
            "line-a",
            "--methods",
            "pseudoinverse",
            "--seeds",
            "1",
            "--workers",
            "1",
            "--quiet",
            "--dask",
            address,
        ]
    )
    assert time.monotonic() - start < 30
    error = capsys.readouterr().err
    assert status == 2 and error.count("\n") == 1 and message in error, error
    assert not folder.exists() or not any(folder.iterdir())


def test_an_address_is_checked_before_connecting():
    for address in (
        "tcp://127.0.0.1",
        "tcp://:8786",
        "127.0.0.1:8786",
        "tcp://host:port",
        "tcp://host:0",
        "udp://127.0.0.1:8786",
    ):
        with pytest.raises(WorkbenchError, match="expects 'local' or"):
            DaskPool(address, 1, 1.0).__enter__()


@pytest.mark.slow  # 8.6 s quiet (its 3 s bound, then the worker's restart); the local pool's test_pool twin is quick
@pytest.mark.xdist_group("dask-scheduler")  # the two tests of the module's scheduler on one worker
def test_a_setup_that_hangs_on_dask_gives_failed_rows_at_the_start_up_limit(tmp_path, scheduler):
    """The method's setup (here, loading a plugin) has its own bound, as on local processes."""
    plugin = tmp_path / "hanging_plugin.py"
    plugin.write_text("import time\ntime.sleep(600.0)\n")
    start = time.monotonic()
    with DaskPool(scheduler, 1, 2.0, ("study_methods", str(plugin)), startup_limit=3.0) as dask:
        rows = [output.row for output in dask.run(quick_items())]
    assert time.monotonic() - start < 300  # the setup sleeps 600 s: it was stopped
    assert [(row["status"], row["message"]) for row in rows] == [
        ("failed", "the worker process did not start within 3 s")
    ]


@pytest.mark.xdist_group("dask-scheduler")
def test_a_task_that_errors_on_dask_is_a_failed_row_with_its_error(scheduler):
    """A plugin that does not load on the worker errors the task itself (outside the method); a
    DaskPool outside ``with`` opens and closes its own client."""
    dask = DaskPool(scheduler, 1, 30.0, ("study_methods", "no_such_plugin_module"))
    rows = [output.row for output in dask.run(quick_items())]
    assert [row["status"] for row in rows] == ["failed"]
    assert rows[0]["message"].startswith("dask: PluginError: plugin module 'no_such_plugin_module' cannot be")
    rows = [output.row for output in DaskPool(scheduler, 1, 30.0, ("study_methods",)).run(quick_items())]
    assert len(rows) == 1 and rows[0]["status"] != "failed", rows[0]["message"]


FAULT = Study(
    "fault",
    "a grid long enough for a worker to be killed in its middle",
    tasks=("line-a", "cyclic-square"),
    seeds=3,
    methods=(MethodSpec("test-center", {"delay": 1.0}), MethodSpec("pseudoinverse")),
)


@pytest.mark.slow  # about 40 s quiet: a LocalCluster whose worker is killed, and the local pool
def test_a_dask_worker_killed_in_the_middle_of_a_study_gives_every_row_of_the_local_pool(tmp_path):
    """A worker's process killed (SIGKILL, as the kernel's OOM killer does) while it solves a row:
    its nanny starts another, the scheduler runs the lost work item again, and the study ends
    with every row, equal to the local pool's, none failed."""
    import os
    import signal
    import threading

    from distributed import Client, LocalCluster

    from workbench.store.results_io import stored_rows

    local = run_study(FAULT, tmp_path / "local", quiet=True, workers=2)
    folder = tmp_path / "dask"
    killed: list[int] = []
    with (
        LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster,
        Client(cluster, set_as_default=False) as client,
    ):
        address, victim = sorted(client.run(os.getpid).items())[0]

        def kill_once_rows_are_in() -> None:  # and the victim is solving one
            deadline = time.monotonic() + 300
            while time.monotonic() < deadline and not (
                stored_rows(folder) >= 3 and client.processing([address]).get(address)
            ):
                time.sleep(0.02)
            os.kill(victim, signal.SIGKILL)
            killed.append(victim)

        killer = threading.Thread(target=kill_once_rows_are_in, daemon=True)
        killer.start()
        dask = run_study(FAULT, folder, quiet=True, workers=2, dask=cluster.scheduler_address)
        killer.join()
        assert killed and victim not in client.run(os.getpid).values()  # it was killed, and replaced
    assert stored_rows(folder) == 12 and (local.failed, dask.failed) == (0, 0)
    pd.testing.assert_frame_equal(comparable(folder), comparable(tmp_path / "local"))
