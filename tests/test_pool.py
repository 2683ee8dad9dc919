"""LocalPool's clocks: a row's time limit counts from when its worker starts it; a worker's
start-up has its own bound; a worker that dies gives failed rows with its exit code; a worker
ignores the stop signals (its parent's to handle)."""

from __future__ import annotations

import time

import pytest

from workbench.interface.registry import load_plugin
from workbench.running.pool import LocalPool, batches
from workbench.running.study import MethodSpec, Study, cells

load_plugin("study_methods")

QUICK = Study("quick", "", tasks=("line-a",), seeds=2, methods=(MethodSpec("test-center"),))


def run_quick_rows(tmp_path, plugin_source: str, time_limit: float, **options) -> tuple[list[dict], float]:
    """The rows of QUICK computed by one worker that loads a plugin file of ``plugin_source`` at
    start-up, and the seconds they took."""
    plugin = tmp_path / "start_up_plugin.py"
    plugin.write_text(plugin_source)
    pool = LocalPool(1, time_limit, ("study_methods", str(plugin)), **options)
    start = time.monotonic()
    rows = [output.row for output in pool.run(batches(cells(QUICK, list(QUICK.methods), ["line-a"], 2)))]
    return sorted(rows, key=lambda row: row["seed"]), time.monotonic() - start


def test_a_slow_start_up_is_not_counted_in_the_time_limit(tmp_path):
    rows, _ = run_quick_rows(tmp_path, "import time\ntime.sleep(4.0)\n", time_limit=2.0)
    assert [row["seed"] for row in rows] == [0, 1]
    assert all(row["status"] != "failed" for row in rows), [row["message"] for row in rows]


def test_a_start_up_that_hangs_gives_failed_rows_at_the_start_up_limit(tmp_path):
    rows, took = run_quick_rows(tmp_path, "import time\ntime.sleep(600.0)\n", time_limit=2.0, startup_limit=3.0)
    assert took < 30
    assert [(row["status"], row["message"]) for row in rows] == [
        ("failed", "the worker process did not start within 3 s")
    ] * 2


def test_a_worker_that_dies_gives_failed_rows_with_its_exit_code(tmp_path):
    rows, _ = run_quick_rows(tmp_path, "import os\nos._exit(3)\n", time_limit=2.0)
    assert [(row["status"], row["message"]) for row in rows] == [
        ("failed", "the worker process died (exit code 3)")
    ] * 2


def test_a_free_worker_takes_the_reusable_work_it_kept_the_model_of_first():
    from workbench.running.pool import _take
    from workbench.running.study import Cell

    def item(task, method, seed):
        return (Cell("s", task, method, (), method, seed, "h"),)

    later = [item("line-b", "direct-inverse", seed) for seed in (0, 1, 2)]
    queue = [item("line-b", "trajopt", 0), *later][::-1]  # reversed: trajopt next, then line-b's seeds 0-2
    kept = {("direct-inverse", (), 2)}  # this worker trained seed 2's model
    assert _take(queue, kept) == later[2]  # taken ahead of the rest
    assert _take(queue, kept) == item("line-b", "trajopt", 0)  # nothing else it kept: the next one
    assert _take(queue, kept) == later[0] and ("direct-inverse", (), 0) in kept  # and now it keeps seed 0's
    assert queue == [later[1]]


@pytest.mark.slow  # about 3 s: a worker spawned
def test_a_worker_signalled_by_itself_with_sigterm_or_ctrl_c_computes_its_rows(tmp_path):
    """Stop signals are the parent's to handle: a worker that gets one (here, from itself, once
    started) ignores it, instead of dying and failing its rows as a worker that died."""
    source = "import os, signal\nos.kill(os.getpid(), signal.SIGTERM)\nos.kill(os.getpid(), signal.SIGINT)\n"
    rows, _ = run_quick_rows(tmp_path, source, time_limit=30.0)
    assert [(row["seed"], row["status"] != "failed") for row in rows] == [(0, True), (1, True)], rows
