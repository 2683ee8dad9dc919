"""Helpers of the fixtures in ``conftest.py``: the paper studies at reduced size run once per test
run (shared by every pytest-xdist worker), and the command line run in-process; and of the tests
that signal a real command: its process group's live processes, the child's default signal
actions."""

from __future__ import annotations

import contextlib
import fcntl
import signal
import subprocess
import sys
import time
import warnings
from dataclasses import dataclass
from pathlib import Path

PAPER_SEEDS = 3
"""Seeds of the paper studies in the tests (at ``quick`` size): the paper modules assert their
per-seed findings over these three."""


@contextlib.contextmanager
def locked(path: Path, block: bool = True):
    """Hold an exclusive lock on the file ``path`` (created) for the block, shared with every
    process; yields False at once, without it, when ``block`` is false and another one holds it."""
    with open(path, "a+") as handle:
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | (0 if block else fcntl.LOCK_NB))
        except BlockingIOError:
            yield False
            return
        try:
            yield True
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


@dataclass(frozen=True)
class PaperRun:
    """The paper studies at reduced size (``PAPER_SEEDS`` seeds, ``quick``) in one folder of the
    test run, each computed once, by whichever worker needs it first: the others read its files
    (:func:`workbench.paper.reproduction.run_paper_study` skips a study whose finding is there for these
    seeds and size). The locks that make a worker wait for another's run are files in ``locks``."""

    folder: Path
    locks: Path

    def study(self, name: str) -> tuple[dict, Path]:
        """Study ``name``'s record (its ``finding.json``) and folder, computed if not there yet."""
        return self._run(name, block=True)

    def _run(self, name: str, block: bool) -> tuple[dict, Path] | None:
        from workbench.paper.reproduction import run_paper_study
        from workbench.running.catalogue import load_study

        with locked(self.locks / name, block) as held:
            if not held:
                return None
            return run_paper_study(load_study(name), self.folder / name, PAPER_SEEDS, quick=True), self.folder / name

    def suite(self) -> list[dict]:
        """The records of ``run_suite`` over every paper study into the folder (``workbench run
        paper --quick``), which writes the suite's ``summary.md``. The studies are computed first,
        each here unless another worker is computing it (those are waited for after the others)."""
        from workbench.paper.reproduction import run_suite
        from workbench.running.catalogue import load_study

        names = load_study("paper").studies
        for name in names:
            self._run(name, block=False)
        for name in names:
            self._run(name, block=True)
        with locked(self.locks / "suite"):
            return run_suite([load_study(n) for n in names], self.folder, PAPER_SEEDS, quick=True, quiet=True)


@dataclass(frozen=True)
class Ran:
    """What a command printed and its exit status, named as :func:`subprocess.run` names them."""

    returncode: int
    stdout: str
    stderr: str


PYTHON_WARNING_FILTERS = [
    ("default", None, DeprecationWarning, "__main__", 0),
    ("ignore", None, DeprecationWarning, None, 0),
    ("ignore", None, PendingDeprecationWarning, None, 0),
    ("ignore", None, ImportWarning, None, 0),
    ("ignore", None, ResourceWarning, None, 0),
]
"""The warning filters of a plain ``python`` (no ``-W``): the ones the real command runs with."""


def show_on_stderr(message, category, filename, lineno, file=None, line=None) -> None:
    """Python's own display of a warning, on the current ``sys.stderr``."""
    (file or sys.stderr).write(warnings.formatwarning(message, category, filename, lineno, line))


def main_in_process(args: list[str]) -> int:
    """The exit status of ``workbench ARGS`` run by :func:`workbench.cli.main` in this process
    (the parser's ``SystemExit`` included), with Python's warnings printed on stderr under a plain
    interpreter's filters, as the real command prints them."""
    from workbench.cli import main

    with warnings.catch_warnings():
        warnings.filters[:] = list(PYTHON_WARNING_FILTERS)
        warnings.showwarning = show_on_stderr
        try:
            status = main(args)
        except SystemExit as exit:
            status = exit.code if isinstance(exit.code, int) else (0 if exit.code is None else 1)
        sys.stdout.flush()
        sys.stderr.flush()
    return status


@contextlib.contextmanager
def isolated_plugins(patch):
    """Within the block, the method registry and the list of loaded plugins are copies (``patch``,
    a ``pytest.MonkeyPatch``, restores them when undone); plugin files loaded in the block are
    forgotten after it. The in-tree methods are registered first (as every command does), so
    that they are not registered in the copy alone."""
    from workbench.interface import registry

    registry.available()
    patch.setattr(registry, "_registry", dict(registry._registry))
    patch.setattr(registry, "_plugins", list(registry._plugins))
    patch.setattr(registry, "_broken", dict(registry._broken))
    patch.setattr(registry, "_warned", set(registry._warned))
    modules = set(sys.modules)
    try:
        yield
    finally:
        for name in set(sys.modules) - modules:
            if name.startswith("workbench_plugin_"):
                del sys.modules[name]


def built_once(folder: Path, build) -> Path:
    """``folder``, made by ``build(folder)`` unless a process made it before (under a lock, so that
    the others wait for the one building it): for a set-up that the tests only copy or read."""
    with locked(folder.with_name(folder.name + ".lock")):
        done = folder.with_name(folder.name + ".built")
        if not done.exists():
            folder.mkdir(parents=True, exist_ok=True)
            build(folder)
            done.touch()
    return folder


def group_processes(group: int) -> list[int]:
    """The live processes of process group ``group`` (Linux /proc)."""
    found = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[2]) == group and fields[0] != "Z":
                found.append(int(entry.name))
    return found


def default_signals() -> None:
    """SIGINT's and SIGTERM's default actions in a child (``preexec_fn``): a shell starts
    background jobs (CI's, perhaps this suite) with SIGINT ignored, and a child inherits that, so
    a Ctrl-C would never reach it."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


def wait_for_rows(folder: Path, process: subprocess.Popen, rows: int, seconds: float = 300) -> None:
    """Poll ``folder``'s store until it has ``rows`` rows, or ``process`` ended, or ``seconds``
    passed: for the tests that signal or kill a run part-way."""
    from workbench.store.results_io import stored_rows

    deadline = time.monotonic() + seconds
    while stored_rows(folder) < rows and process.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
