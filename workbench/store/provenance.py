"""Where and with what a study's rows were computed, recorded when they are computed.

A summary is rebuilt from a study folder's files alone, so the machine, the package versions and
the commit it names must be those of the run that computed the rows, not of the ``workbench
report`` that rebuilds it: :func:`environment` is read at run time and stored in the folder
(a grid study's store, one record per run that computed rows, exported as ``runs.jsonl``; ``finding.json`` for a
paper study), and :func:`describe` turns such a record into the summary's sentence. The same
files give the same summary, byte for byte.
"""

from __future__ import annotations

import datetime as dt
import functools
import os
import platform
import subprocess
from collections import Counter
from collections.abc import Iterable
from importlib import metadata
from pathlib import Path
from typing import Any

PACKAGES = ("edof-workbench", "numpy", "pandas", "torch", "casadi", "pin", "matplotlib")


def _cpu() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return f"{line.split(':', 1)[1].strip()} ({os.cpu_count()} cores)"
    except OSError:
        pass
    return f"{platform.processor() or platform.machine()} ({os.cpu_count()} cores)"


def _commit() -> str:
    root = Path(__file__).resolve().parents[2]
    try:
        commit = subprocess.run(
            ["git", "-C", str(root), "rev-parse", "--short", "HEAD"],
            capture_output=True,
            text=True,
            timeout=10,
            check=True,
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
            capture_output=True,
            text=True,
            timeout=10,
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return "unknown (not a git checkout)"
    return commit + (" (with uncommitted changes)" if dirty else "")


@functools.cache
def code_identity() -> str:
    """The package version and git commit of this process's code, as a row's ``code`` column
    (``edof-workbench 0.1.0 at commit f079a1f``): read once per process, so that each worker
    names the code that computed its rows."""
    try:
        version = metadata.version("edof-workbench")
    except metadata.PackageNotFoundError:
        version = "(not installed)"
    return f"edof-workbench {version} at commit {_commit()}"


def environment() -> dict[str, Any]:
    """This process's date (UTC, to the minute), CPU, Python, package versions and git commit."""
    versions = {}
    for package in PACKAGES:
        try:
            versions[package] = metadata.version(package)
        except metadata.PackageNotFoundError:
            continue
    return {
        "date": dt.datetime.now(dt.UTC).strftime("%Y-%m-%d %H:%M UTC"),
        "cpu": _cpu(),
        "python": platform.python_version(),
        "packages": versions,
        "commit": _commit(),
    }


def describe(record: dict[str, Any]) -> str:
    """One sentence naming ``record``'s date, CPU, Python, package versions and commit."""
    versions = ", ".join(f"{name} {version}" for name, version in record.get("packages", {}).items())
    return (
        f"Computed {record.get('date', 'at an unrecorded date')} on {record.get('cpu', 'an unrecorded CPU')}, "
        f"Python {record.get('python', '?')}; {versions}; commit {record.get('commit', 'unknown')}."
    )


def runs_paragraph(runs: list[dict[str, Any]]) -> str:
    """The summary's provenance: each run that computed rows (:func:`environment` and ``rows``),
    or a note that none was recorded."""
    if not runs:
        return "No run recorded its machine in this folder."
    if len(runs) == 1:
        return describe(runs[0])
    return " ".join(f"Run {k} ({run.get('rows', '?')} rows): {describe(run)}" for k, run in enumerate(runs, 1))


def code_sentence(rows: Iterable[tuple[str, str, str]]) -> str:
    """The summary's sentence on which code computed which rows, from each row's ``code``,
    ``method`` and ``method_version``: how many rows each code (package version and commit)
    computed, and each method's versions with their rows; ``""`` for no rows."""
    rows = list(rows)
    if not rows:
        return ""
    unrecorded = "code unrecorded (rows of an earlier layout)"
    codes = Counter(code or unrecorded for code, _, _ in rows)
    versions = Counter((method, version or "unrecorded") for _, method, version in rows)
    by_code = "; ".join(f"{code} ({_count(n)})" for code, n in sorted(codes.items()))
    by_method = ", ".join(f"{method} {version} ({_count(n)})" for (method, version), n in sorted(versions.items()))
    return f"Rows computed by {by_code}; method versions: {by_method}."


def _count(n: int) -> str:
    return f"{n} row{'s' if n != 1 else ''}"
