"""Soak the results store: kill a running study at random points, damage its files, resume.

``python benchmarks/soak.py --kills 200`` runs a study of 120 rows (the test methods of
``tests/study_methods.py``: a quick one, a slow one and one that always raises, on four tasks,
ten seeds) into a folder, and again and again: starts the run, kills it (SIGKILL, or SIGINT as
Ctrl-C would, to the run and its workers) at a random moment of its start-up, rows or export,
and between runs damages a random file of the folder (the store or its journal truncated,
garbled or removed; a CSV export cut, garbled, doubled or emptied; stale temporary files; the lock
file removed). A study that finishes has its store removed and its results export cut, so that
the next run has rows to compute again. Once ``--kills`` runs have been stopped part-way, a last
run finishes the study, and its rows are compared with those of an uninterrupted run: every table
but its measured times must be equal, with no row lost or doubled. It prints one line per kill and
a summary, and exits 1 if the rows differ.

This is a reliability check, not a speed benchmark; it takes about a second or two a kill.
"""

from __future__ import annotations

import argparse
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

import numpy as np
import pandas as pd

from workbench.store.results_io import read_table, stored_rows

ROOT = Path(__file__).resolve().parents[1]
TESTS = ROOT / "tests"

RUNNER = textwrap.dedent("""
    import sys
    sys.path.insert(0, {tests!r})
    from workbench.interface.registry import load_plugin
    from workbench.running.study import MethodSpec, Study
    from workbench.running.study_runner import run_study
    load_plugin("study_methods")

    SOAK = Study("soak", "120 quick rows", tasks=("line-a", "line-b", "toy-linear", "cyclic-square"), seeds=10,
                 methods=(MethodSpec("test-center"), MethodSpec("test-center", {{"delay": 0.02}}, "slow-center"),
                          MethodSpec("test-raiser")))
    if __name__ == "__main__":  # worker processes are spawned: they import this file too
        run_study(SOAK, sys.argv[1], quiet=True, workers=2)
""")
ROWS = 4 * 10 * 3
TABLES = ("results.csv", "histories.csv", "trajectories.csv")


FILES = (
    "results.sqlite",
    "results.sqlite-wal",
    "results.csv",
    "histories.csv",
    "trajectories.csv",
    "runs.jsonl",
    ".lock",
)
"""The files a damage picks from: the store, its journal, the exports, the runs, the lock."""


def damage(folder: Path, rng: np.random.Generator) -> str:
    """Damage one of the folder's :data:`FILES` at random; what was done."""
    files = [folder / name for name in FILES if (folder / name).exists()]
    if not files:
        return "nothing to damage"
    path = files[rng.integers(len(files))]
    data = path.read_bytes()
    kind = rng.choice(["truncate", "garble", "double a line", "empty", "remove", "stale temporary"])
    if kind == "truncate" and data:
        path.write_bytes(data[: rng.integers(len(data))])
    elif kind == "garble" and data:
        at = rng.integers(len(data))
        path.write_bytes(data[:at] + bytes(rng.integers(0, 256, 16, dtype=np.uint8)) + data[at + 16 :])
    elif kind == "double a line" and data.count(b"\n") > 2:
        lines = data.split(b"\n")
        at = rng.integers(1, len(lines) - 1)
        path.write_bytes(b"\n".join(lines[: at + 1] + lines[at:]))
    elif kind == "empty":
        path.write_bytes(b"")
    elif kind == "remove":
        path.unlink()
    else:
        kind = "stale temporary beside"
        (folder / f".{path.name}.x1y2z3.tmp").write_bytes(data[: len(data) // 2])
    return f"{kind} {path.name}"


def undo(folder: Path, rng: np.random.Generator) -> str:
    """Give a finished study work again: its store removed and its results export cut after a
    random line, as if both were lost; what was done."""
    (folder / "results.sqlite").unlink(missing_ok=True)
    if not (folder / "results.csv").exists():
        return "store removed (results.csv was already gone)"
    lines = (folder / "results.csv").read_bytes().split(b"\n")
    keep = int(rng.integers(1, len(lines) - 1))
    (folder / "results.csv").write_bytes(b"\n".join(lines[:keep]) + b"\n")
    return f"store removed, results.csv cut to {keep - 1} rows"


def comparable(folder: Path) -> dict[str, pd.DataFrame]:
    return {
        name: read_table(folder, name).drop(
            columns=["wall_s", "setup_s", "seconds_to_tol", "shared_by", "seconds"], errors="ignore"
        )
        for name in TABLES
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--kills", type=int, default=200, help="runs to stop part-way (default 200)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--keep", action="store_true", help="keep the folders (their path is printed)")
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    work = Path(tempfile.mkdtemp(prefix="soak-"))
    script = work / "runner.py"
    script.write_text(RUNNER.format(tests=str(TESTS)))
    reference, folder = work / "reference", work / "soaked"
    start = time.perf_counter()
    subprocess.run([sys.executable, str(script), str(reference)], check=True)
    kills, damages, finished = {"start-up": 0, "rows": 0, "export": 0}, 0, 0
    while sum(kills.values()) < args.kills:
        if stored_rows(folder) == ROWS:
            print(f"  finished; {undo(folder, rng)}", flush=True)
        errors = work / "stderr.txt"
        with open(errors, "w") as stderr:
            process = subprocess.Popen(
                [sys.executable, str(script), str(folder)],
                start_new_session=True,
                stdout=subprocess.DEVNULL,
                stderr=stderr,
            )
        began, before = time.monotonic(), stored_rows(folder)
        if rng.random() < 0.25:  # in the start-up (imports, workers, opening or rebuilding the store)
            target, deadline = ROWS + 1, began + rng.uniform(0.05, 3.0)
        else:  # among the rows, or in the export once they are all there: a random number more rows
            target, deadline = before + rng.integers(1, 30), began + 120
        while process.poll() is None and stored_rows(folder) < target and time.monotonic() < deadline:
            time.sleep(0.002)
        time.sleep(rng.uniform(0, 0.02))
        at, now = time.monotonic() - began, stored_rows(folder)
        how = "SIGINT" if rng.random() < 0.2 else "SIGKILL"
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGINT if how == "SIGINT" else signal.SIGKILL)
            process.wait()
            phase = "start-up" if now == before else "export" if now == ROWS else "rows"
            kills[phase] += 1
            print(f"kill {sum(kills.values())} ({phase}): {how} after {at:.2f} s, {now} rows stored", flush=True)
        else:
            finished += 1
            refused = [w for w in errors.read_text().split() if w.startswith(str(folder)) and w.endswith(".csv:")]
            if process.returncode and refused:  # "X.csv: ... not a workbench table: move the file away"
                Path(refused[0].rstrip(":")).unlink()  # as the one-line error tells the user to
                print(f"  refused in one line; moved away {Path(refused[0]).name}", flush=True)
        if rng.random() < 0.5:
            damages += 1
            print(f"  damage: {damage(folder, rng)}", flush=True)
    done = subprocess.run([sys.executable, str(script), str(folder)], capture_output=True, text=True)
    soaked, expected = comparable(folder), comparable(reference)
    same = all(soaked[n].reset_index(drop=True).equals(expected[n].reset_index(drop=True)) for n in TABLES)
    results = soaked["results.csv"]
    doubled = int(results.duplicated(["study", "task", "method", "param_hash", "seed"]).sum())
    print(
        f"{sum(kills.values())} kills ({kills['start-up']} in the start-up, {kills['rows']} among the rows, "
        f"{kills['export']} after the last row), {damages} damages, {finished} runs that finished before their "
        "kill; last run "
        f"exit {done.returncode}; {len(results)} rows of {ROWS}, {doubled} doubled; tables equal to the "
        f"uninterrupted run's: {same}; {time.perf_counter() - start:.0f} s"
    )
    if args.keep:
        print(f"folders in {work}")
    else:
        shutil.rmtree(work)
    return 0 if same and done.returncode == 0 and len(results) == ROWS and not doubled else 1


if __name__ == "__main__":
    sys.exit(main())
