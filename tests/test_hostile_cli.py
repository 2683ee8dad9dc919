"""A corpus of bad command lines: each is refused with one line on stderr that names the problem,
exit status 2, no traceback, nothing on stdout, and nothing written; then the cases that need a
solve or a study folder: a method's breach of its contract is its failed row (the same in
``workbench solve`` and in a study), ``--json`` is strict JSON whatever the solver prints, and a
full disk or a refused permission while writing is one line naming the file.

The corpus runs in process (:func:`workbench.cli.main`), each case in a fresh folder that is also
the working directory, so that a default output folder would show as a file written."""

from __future__ import annotations

import errno
import json
import os
import shutil
import subprocess
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import pytest
from shared import built_once

from workbench.cli import main
from workbench.errors import WorkbenchError
from workbench.interface.registry import load_plugin
from workbench.measure.metrics import BREACH
from workbench.running.study import MethodSpec, Study
from workbench.running.study_runner import run_study
from workbench.store.results_io import read_table

load_plugin("study_methods")

TESTS = Path(__file__).resolve().parent
SOLVE = ("solve", "line-a", "pseudoinverse")


@dataclass(frozen=True)
class Case:
    """A bad command line: ``argv`` (``{tmp}`` stands for the case's folder), the words its one
    line must contain, files to make first (path in the folder -> content; a path ending in ``/``
    is a folder) and a change to make while it runs (``monkeypatch`` -> None)."""

    argv: tuple[str, ...]
    words: str
    files: tuple[tuple[str, str], ...] = ()
    patch: Callable[[pytest.MonkeyPatch], None] | None = None


def _read_only(monkeypatch: pytest.MonkeyPatch) -> None:
    """Every folder reads as not writable (root writes anywhere, so chmod cannot show it)."""
    monkeypatch.setattr("workbench.files.os.access", lambda path, mode: False)


CASES: dict[str, Case] = {
    # the command itself
    "no-command": Case((), "the following arguments are required: command"),
    "unknown-command": Case(("frobnicate",), "invalid choice: 'frobnicate'"),
    "load-missing-file": Case(("--load", "{tmp}/nowhere.py", "list"), "nowhere.py' does not exist"),
    "load-missing-module": Case(("--load", "no_such_module_xyz", "list"), "'no_such_module_xyz' cannot be imported"),
    "load-broken-file": Case(
        ("--load", "{tmp}/broken.py", "list"), "cannot be loaded: SyntaxError", files=(("broken.py", "def (:\n"),)
    ),
    "describe-unknown": Case(("describe", "nope"), "unknown method 'nope'"),
    "describe-nothing": Case(("describe",), "the following arguments are required: method"),
    # solve: the task and the method
    "solve-unknown-task": Case(("solve", "nope", "pseudoinverse"), "unknown task 'nope'"),
    "solve-unknown-method": Case(("solve", "line-a", "nope"), "unknown method 'nope'"),
    "solve-missing-task-file": Case(("solve", "{tmp}/missing.toml", "pseudoinverse"), "missing.toml' does not exist"),
    # solve: the seed
    "seed-negative": Case((*SOLVE, "--seed", "-1"), "--seed must be an integer from 0 to 4294967295, got -1"),
    "seed-too-large": Case((*SOLVE, "--seed", "4294967296"), "--seed must be an integer from 0 to 4294967295"),
    "seed-word": Case((*SOLVE, "--seed", "abc"), "argument --seed: invalid int value: 'abc'"),
    "seed-fraction": Case((*SOLVE, "--seed", "1.5"), "argument --seed: invalid int value: '1.5'"),
    # solve: the parameters
    "set-no-equals": Case((*SOLVE, "--set", "damping"), "--set expects KEY=VALUE, got 'damping'"),
    "set-no-key": Case((*SOLVE, "--set", "=3"), "--set expects KEY=VALUE, got '=3'"),
    "set-twice": Case(
        (*SOLVE, "--set", "start=center", "start=random"), "--set start is given twice ('center', then 'random')"
    ),
    "set-unknown": Case((*SOLVE, "--set", "colour=red"), "has no parameter 'colour'"),
    "iterations-huge": Case(
        (*SOLVE, "--set", f"max_iterations={10**30}"),
        f"max_iterations must be an integer from -1000000000 to 1000000000, got {10**30}",
    ),
    "iterations-negative": Case((*SOLVE, "--set", "max_iterations=-1"), "max_iterations must be >= 1, got -1"),
    "iterations-nan": Case((*SOLVE, "--set", "max_iterations=nan"), "max_iterations must be int, got 'nan'"),
    "iterations-fraction": Case((*SOLVE, "--set", "max_iterations=2.5"), "max_iterations must be int, got '2.5'"),
    "iterations-past-int64": Case((*SOLVE, "--set", f"max_iterations={2**63}"), "max_iterations must be an integer"),
    "damping-overflow": Case((*SOLVE, "--set", "damping=1e400"), "damping must be a finite number, got 1e400"),
    "damping-nan": Case((*SOLVE, "--set", "damping=nan"), "damping must be a finite number, got nan"),
    "damping-inf": Case((*SOLVE, "--set", "damping=inf"), "damping must be a finite number, got inf"),
    "damping-minus-inf": Case((*SOLVE, "--set", "damping=-inf"), "damping must be a finite number, got -inf"),
    "damping-negative": Case((*SOLVE, "--set", "damping=-1"), "damping must be >= 0, got -1"),
    "damping-word": Case((*SOLVE, "--set", "damping=lots"), "damping must be float, got 'lots'"),
    "start-unknown": Case((*SOLVE, "--set", "start=sideways"), "start must be one of center, random"),
    "tolerance-zero": Case((*SOLVE, "--set", "tolerance=0"), "tolerance must be > 0"),
    "alpha-inf": Case(
        ("solve", "line-a", "jacobian-transpose", "--set", "alpha=inf"), "alpha must be a finite number, got inf"
    ),
    "options-nan": Case(
        ("solve", "line-a", "trajopt", "--set", 'options={"ipopt.tol": NaN}'),
        "options['ipopt.tol'] must be a finite number, got nan",
    ),
    "options-not-json": Case(("solve", "line-a", "trajopt", "--set", "options={oops"), "cannot parse options="),
    "starts-huge": Case(
        ("solve", "line-a", "trajopt", "--set", "starts=100000000000"),
        "starts must be an integer from -1000000000 to 1000000000, got 100000000000",
    ),
    "hidden-huge": Case(
        ("solve", "line-a", "direct-inverse", "--set", "hidden=[32, 100000000000]"), "hidden[1] must be an integer from"
    ),
    "trials-zero": Case(
        ("solve", "line-a", "sequential-network", "--set", "trials=0"), "trials must be an integer >= 1, got 0"
    ),
    "record-every-zero": Case((*SOLVE, "--record-every", "0"), "--record-every must be >= 1, got 0"),
    # solve: the plot's path, refused before anything is computed
    "plot-folder": Case(
        (*SOLVE, "--plot", "{tmp}/figures"),
        "is a folder; give a file name ending in .png, .svg, .pdf",
        files=(("figures/", ""),),
    ),
    "plot-no-extension": Case((*SOLVE, "--plot", "{tmp}/figure"), "has no extension; give a file name ending in .png"),
    "plot-bmp": Case((*SOLVE, "--plot", "{tmp}/figure.bmp"), "unsupported format '.bmp'; supported: .png, .svg, .pdf"),
    "plot-jpeg": Case((*SOLVE, "--plot", "{tmp}/figure.jpeg"), "unsupported format '.jpeg'"),
    "plot-missing-folder": Case((*SOLVE, "--plot", "{tmp}/missing/figure.png"), "missing' does not exist"),
    "plot-under-a-file": Case(
        (*SOLVE, "--plot", "{tmp}/notes.txt/figure.png"), "notes.txt' is not a folder", files=(("notes.txt", "notes"),)
    ),
    "plot-read-only": Case(
        (*SOLVE, "--plot", "{tmp}/figure.png"), "cannot be written (read-only, or no permission)", patch=_read_only
    ),
    # run: a grid study
    "run-unknown-study": Case(("run", "nope"), "unknown study 'nope'"),
    "run-methods-empty": Case(("run", "compare", "--methods", ""), "argument --methods: expects comma-separated names"),
    "run-tasks-empty": Case(("run", "compare", "--tasks", ""), "argument --tasks: expects comma-separated names"),
    "run-tasks-comma": Case(("run", "compare", "--tasks", ","), "argument --tasks: expects comma-separated names"),
    "run-methods-gap": Case(
        ("run", "compare", "--methods", "pseudoinverse,,trajopt"),
        "argument --methods: has an empty name in 'pseudoinverse,,trajopt'",
    ),
    "run-unknown-method": Case(("run", "compare", "--methods", "nope", "--seeds", "1"), "unknown method 'nope'"),
    "run-unknown-task": Case(("run", "compare", "--tasks", "nope", "--seeds", "1"), "has no task 'nope'"),
    "run-seeds-zero": Case(("run", "compare", "--seeds", "0"), "--seeds must be >= 1, got 0"),
    "run-seeds-word": Case(("run", "compare", "--seeds", "ten"), "argument --seeds: invalid int value: 'ten'"),
    "run-quick-grid": Case(("run", "compare", "--quick"), "--quick applies to paper studies"),
    "run-workers-word": Case(("run", "compare", "--workers", "many"), "argument --workers: invalid int value"),
    "run-time-limit-word": Case(
        ("run", "compare", "--time-limit", "soon"), "argument --time-limit: invalid float value"
    ),
    # run: a paper study
    "paper-seeds-zero": Case(
        ("run", "paper-fig9", "--seeds", "0"), "--seeds must be from 1 to 1000 for paper study 'paper-fig9', got 0"
    ),
    "paper-seeds-negative": Case(("run", "paper-fig9", "--seeds", "-3"), "--seeds must be from 1 to 1000"),
    "paper-seeds-huge": Case(("run", "paper-fig9", "--seeds", "1001"), "--seeds must be from 1 to 1000"),
    "paper-suite-seeds": Case(
        ("run", "paper", "--seeds", "0"), "--seeds must be from 1 to 1000 for paper study 'paper'"
    ),
    "paper-methods": Case(
        ("run", "paper-fig9", "--methods", "pseudoinverse"), "--methods does not apply to paper study"
    ),
    "paper-tasks": Case(("run", "paper-fig9", "--tasks", "line-a"), "--tasks does not apply to paper study"),
    "paper-time-limit": Case(("run", "paper-fig9", "--time-limit", "5"), "--time-limit does not apply to paper study"),
    "paper-record-every": Case(("run", "paper-fig9", "--record-every", "2"), "--record-every does not apply"),
    "paper-dask": Case(("run", "paper-fig9", "--dask", "local"), "--dask does not apply to paper study"),
    # check
    "check-unknown-method": Case(("check", "nope"), "unknown method 'nope'"),
    "check-tasks-empty": Case(("check", "pseudoinverse", "--tasks", ""), "argument --tasks: expects comma-separated"),
    # report and plot
    "report-missing-folder": Case(("report", "{tmp}/nowhere"), "nowhere does not exist or is not a folder"),
    "plot-missing-folder-rebuild": Case(("plot", "{tmp}/nowhere"), "nowhere does not exist or is not a folder"),
    "plot-a-file": Case(
        ("plot", "{tmp}/notes.txt"), "notes.txt does not exist or is not a folder", files=(("notes.txt", "notes"),)
    ),
    "report-empty-folder": Case(
        ("report", "{tmp}/empty"), "has no results.sqlite nor results.csv", files=(("empty/", ""),)
    ),
}


def _files(folder: Path) -> set[Path]:
    """Every file and folder under ``folder``."""
    return set(folder.rglob("*"))


def _lay_out(folder: Path, files: tuple[tuple[str, str], ...]) -> None:
    """Make the case's files (a name ending in ``/``: a folder)."""
    for name, content in files:
        path = folder / name
        if name.endswith("/"):
            path.mkdir(parents=True)
        else:
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(content)


def test_the_corpus_is_large():
    assert len(CASES) >= 50


@pytest.mark.parametrize("name", sorted(CASES))
def test_hostile_command_line(name, tmp_path, capsys, monkeypatch):
    case = CASES[name]
    _lay_out(tmp_path, case.files)
    monkeypatch.chdir(tmp_path)
    if case.patch is not None:
        case.patch(monkeypatch)
    before = _files(tmp_path)
    status = _status([word.replace("{tmp}", str(tmp_path)) for word in case.argv])
    captured = capsys.readouterr()
    assert status == 2, captured
    assert captured.out == ""
    assert captured.err.count("\n") == 1 and captured.err.startswith("workbench: error: "), captured.err
    assert case.words in captured.err, captured.err
    assert "Traceback" not in captured.err
    assert _files(tmp_path) == before, "a refused command wrote files"


def _status(argv: list[str]) -> int:
    """:func:`main`'s exit status, also where argparse exits instead of returning."""
    try:
        return main(argv)
    except SystemExit as exit:
        return exit.code


# -- a method's breach of its contract: its failed row, the same in solve and in a study --------

BREACHES = {
    "test-not-a-solution": "solve returned a dict, not a Solution",
    "test-wrong-shape": "solution, sequence 'horizontal': x has shape (5, 7), expected (5, 6)",
    "test-out-of-bounds": "solution, sequence 'horizontal', step 0: unit 0 is 50, outside its bounds [-1, 1]",
    "test-no-x": "solution.x is a NoneType, not a list of one (n_steps, dof) array per sequence",
}


def _solve_row(method: str, capsys) -> tuple[int, dict]:
    """``workbench solve line-a METHOD --json`` in process: the status and the JSON row."""
    status = main(["solve", "line-a", method, "--json"])
    captured = capsys.readouterr()
    assert "Traceback" not in captured.err
    return status, json.loads(captured.out)


@pytest.mark.parametrize("method", sorted(BREACHES))
def test_a_breach_of_the_contract_is_the_methods_failed_row_in_solve(method, capsys):
    status, row = _solve_row(method, capsys)
    assert status == 0
    assert row["status"] == "failed" and row["x"] == [] and row["max_error"] is None
    assert row["message"] == f"{BREACH}: {BREACHES[method]}"


def test_a_breach_of_the_contract_is_the_same_failed_row_in_a_study(tmp_path, capsys):
    study = Study(
        "breaches",
        "methods that break the contract",
        tasks=("line-a",),
        seeds=1,
        methods=tuple(MethodSpec(method) for method in sorted(BREACHES)),
    )
    done = run_study(study, tmp_path, quiet=True, workers=1)
    assert done.total == done.failed == len(BREACHES)
    rows = read_table(tmp_path, "results.csv").set_index("method")
    for method, words in BREACHES.items():
        assert rows.loc[method, "message"] == f"{BREACH}: {words}", method
        assert _solve_row(method, capsys)[1]["message"] == rows.loc[method, "message"]


# -- --json: strict JSON on stdout, whatever the method prints --------------------------------


def _strict(text: str):
    """``text`` parsed as strict JSON: NaN and Infinity refused."""

    def refuse(constant):
        raise ValueError(f"not strict JSON: {constant}")

    return json.loads(text, parse_constant=refuse)


def test_json_is_strict_where_the_row_has_nan(capsys):
    assert main(["solve", "line-a", "test-center", "--json"]) == 0  # misses: no time to tolerance
    payload = _strict(capsys.readouterr().out)
    assert payload["status"] == "not_satisfied" and payload["iterations_to_tol"] is None


def test_what_a_method_prints_goes_to_stderr_not_into_the_json(capfd):
    assert main(["solve", "line-a", "test-chatty", "--json"]) == 0
    captured = capfd.readouterr()
    assert _strict(captured.out)["status"] == "not_satisfied"
    assert "chatty: print() to sys.stdout" in captured.err and "chatty: write to file descriptor 1" in captured.err


def test_ipopts_output_stays_off_stdout_of_the_real_command():
    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "workbench",
            "solve",
            "line-a",
            "trajopt",
            "--json",
            "--set",
            'options={"ipopt.print_level": 5}',
            "starts=1",
        ],
        capture_output=True,
        text=True,
        timeout=120,
        cwd="/tmp",
    )
    assert out.returncode == 0, out.stderr
    assert _strict(out.stdout)["status"] == "satisfied"
    assert "This is Ipopt" in out.stderr and "Ipopt" not in out.stdout


# -- a full disk or a refused permission while writing: one line naming the file ---------------

WRITE_ERRORS = {
    errno.ENOSPC: "cannot write {path}: No space left on device",
    errno.EDQUOT: "cannot write {path}: Disk quota exceeded",
    errno.EROFS: "cannot write {path}: Read-only file system",
    errno.EACCES: "{path}: Permission denied (no permission to write or read it)",
    errno.EPERM: "{path}: Operation not permitted (no permission to write or read it)",
}


STUDY_FOLDER = pytest.mark.xdist_group("hostile-cli-study")
"""On one pytest-xdist worker, the tests that copy :func:`study_folder`: it is built there while the
other workers go on, instead of their waiting for its lock."""


def _failing_replace(number: int) -> Callable[..., None]:
    """``os.replace`` as it fails on a full disk (or read-only ...): the error names the source."""

    def replace(source, target):
        raise OSError(number, os.strerror(number), str(source), None, str(target))

    return replace


@pytest.mark.parametrize("number", sorted(WRITE_ERRORS), ids=lambda n: errno.errorcode[n])
def test_a_write_error_of_the_plot_is_one_line_naming_the_file(number, tmp_path, capsys, monkeypatch):
    monkeypatch.setattr("workbench.files.os.replace", _failing_replace(number))
    path = tmp_path / "figure.png"
    assert main([*SOLVE, "--plot", str(path)]) == 2
    err = capsys.readouterr().err
    assert err == "workbench: error: " + WRITE_ERRORS[number].format(path=path) + "\n"
    assert list(tmp_path.iterdir()) == []  # neither the figure nor its temporary file


@STUDY_FOLDER
def test_a_full_disk_writing_the_summary_is_one_line(study_folder, tmp_path, capsys, monkeypatch):
    folder = tmp_path / "study"
    shutil.copytree(study_folder, folder)

    def full(descriptor):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr("workbench.files.os.fsync", full)
    assert main(["report", str(folder)]) == 2
    err = capsys.readouterr().err
    assert err == f"workbench: error: cannot write {folder / 'summary.md'}: No space left on device\n"


def test_another_os_error_is_still_a_bug(tmp_path, monkeypatch):
    monkeypatch.setattr("workbench.files.os.replace", _failing_replace(errno.EIO))
    with pytest.raises(OSError) as raised:
        main([*SOLVE, "--plot", str(tmp_path / "figure.png")])
    assert raised.value.errno == errno.EIO


# -- workbench plot and report on a study folder missing one of its tables ---------------------


@pytest.fixture(scope="session")
def study_folder(run_folder) -> Path:
    """A small study's folder, run once per test run (the tests copy it)."""

    def run(folder: Path) -> None:
        options = "--seeds 1 --tasks toy-linear --methods pseudoinverse --workers 1 --quiet"
        assert main(["run", "compare", *options.split(), "--out", str(folder)]) == 0

    return built_once(run_folder / "hostile-cli-study", run)


@STUDY_FOLDER
@pytest.mark.parametrize("table", ["histories.csv", "trajectories.csv"])
def test_plot_and_report_without_one_of_the_exports_read_the_store_and_report_writes_it_again(
    table, study_folder, tmp_path, capsys
):
    folder = tmp_path / "study"
    shutil.copytree(study_folder, folder)
    exported = (folder / table).read_bytes()
    (folder / table).unlink()
    assert main(["plot", str(folder)]) == 0 and main(["report", str(folder)]) == 0
    assert capsys.readouterr().err == "" and (folder / table).read_bytes() == exported


@STUDY_FOLDER
@pytest.mark.parametrize("table", ["histories.csv", "trajectories.csv"])
def test_plot_without_the_store_and_one_of_its_tables_is_one_line(table, study_folder, tmp_path, capsys):
    """Copied without its store, a folder is rebuilt from its CSVs: with a table gone, no cell is
    complete, its lines are quarantined (one warning per file) and plot says there is no row."""
    folder = tmp_path / "study"
    shutil.copytree(study_folder, folder)
    (folder / "results.sqlite").unlink()
    (folder / table).unlink()
    assert main(["plot", str(folder)]) == 2
    lines = capsys.readouterr().err.splitlines()
    assert all(line.startswith("workbench: warning: ") for line in lines[:-1]) and len(lines) >= 2
    assert (
        lines[-1]
        == f"workbench: error: {folder} has no complete rows (see any warning above): 'workbench run' computes them"
    )
    assert (folder / "results.csv.quarantine").exists()


# -- a plant with no degrees of freedom: one line on every path, before any row ----------------

RIGID_URDF = """<robot name="rigid">
  <link name="base_link"/><link name="tip"/>
  <joint name="j1" type="fixed"><parent link="base_link"/><child link="tip"/><origin xyz="0.3 0 0"/></joint>
</robot>
"""
RIGID_WORDS = "rigid.toml: task 'rigid': plant 'rigid' has no degrees of freedom (a URDF of only fixed joints?)"


@pytest.fixture
def rigid_task(tmp_path) -> Path:
    """A task file whose plant is a URDF of only fixed joints."""
    (tmp_path / "rigid.urdf").write_text(RIGID_URDF)
    path = tmp_path / "rigid.toml"
    path.write_text(
        'name = "rigid"\nplant = { urdf = "rigid.urdf", frames = ["tip"] }\n[[sequences]]\ntargets = [[0.3, 0, 0]]\n'
    )
    return path


def _rigid_study(task: Path) -> Study:
    return Study("rigid", "a plant without a unit", tasks=(str(task),), seeds=1, methods=(MethodSpec("pseudoinverse"),))


@pytest.mark.parametrize("command", ["solve", "check", "run"])
def test_a_plant_without_a_unit_is_one_line_on_every_command(command, rigid_task, tmp_path, capfd, monkeypatch):
    monkeypatch.setattr("workbench.running.catalogue.load_study", lambda name: _rigid_study(rigid_task))
    argv = {
        "solve": ["solve", str(rigid_task), "pseudoinverse"],
        "check": ["check", "pseudoinverse", "--tasks", str(rigid_task)],
        "run": ["run", "rigid", "--out", str(tmp_path / "out"), "--quiet"],
    }[command]
    assert _status(argv) == 2
    captured = capfd.readouterr()
    assert captured.out == ""
    assert captured.err.count("\n") == 1 and RIGID_WORDS in captured.err, captured.err
    assert not (tmp_path / "out").exists()


def test_run_study_refuses_a_plant_without_a_unit_before_any_row(rigid_task, tmp_path):
    with pytest.raises(WorkbenchError, match=r"task 'rigid': plant 'rigid' has no degrees of freedom"):
        run_study(_rigid_study(rigid_task), tmp_path / "out", quiet=True, workers=1)
    assert not (tmp_path / "out").exists()


@pytest.mark.slow  # a process of its own; test_hostile_task_files.py reads descriptor 2 in process (capfd)
def test_the_urdf_parsers_own_output_stays_off_the_real_commands_stderr(tmp_path):
    """urdfdom writes from C++ to file descriptor 2: a real process shows all that reaches it."""
    (tmp_path / "arm.urdf").write_text(
        RIGID_URDF.replace('type="fixed"', 'type="revolute"').replace("/></joint>", '/><axis xyz="0 0 1"/></joint>')
    )
    task = tmp_path / "arm.toml"
    task.write_text(
        'name = "a"\nplant = { urdf = "arm.urdf", frames = ["tip"] }\n[[sequences]]\ntargets = [[0.3, 0, 0]]\n'
    )
    out = subprocess.run(
        [sys.executable, "-m", "workbench", "solve", str(task), "pseudoinverse"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 2 and out.stdout == ""
    assert out.stderr == (
        f"workbench: error: {task}: plant.urdf: Pinocchio could not read the URDF {tmp_path / 'arm.urdf'}: "
        "Joint [j1] is of type REVOLUTE but it does not specify limits.\n"
    )
