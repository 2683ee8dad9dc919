"""The command line as a user runs it: its commands in-process (``workbench_main``: the exit
status and what it writes to stdout and stderr), and as a subprocess of the installed
``workbench`` where the process is the subject: the real command's exit status, a closed pipe."""

from __future__ import annotations

import json
import shlex
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from workbench import load_task
from workbench.cli import EXAMPLES, build_parser
from workbench.interface.registry import get

ROOT = Path(__file__).resolve().parents[1]


def real_workbench(*args: str, cwd=None) -> subprocess.CompletedProcess:
    """``workbench ARGS`` run as a subprocess of this interpreter."""
    return subprocess.run(
        [sys.executable, "-m", "workbench", *args], capture_output=True, text=True, cwd=cwd, timeout=120
    )


@pytest.fixture
def workbench(workbench_main):
    """``workbench ARGS`` run in-process (conftest's ``workbench_main``)."""
    return workbench_main


def test_list_shows_methods_tasks_and_studies(workbench):
    out = workbench("list")
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert lines[0] == "methods:" and "tasks:" in lines and "studies:" in lines
    assert any(line.split()[0] == "pseudoinverse" for line in lines[1:] if line.startswith("  "))
    for name in ("toy-linear", "cyclic-square", "two-arm", "planar-2link-arc", "four-squares"):
        assert any(line.split() and line.split()[0] == name for line in lines), name
    described = {line.split()[0]: line.split(maxsplit=1)[1] for line in lines if line.startswith("  ")}
    assert described["trajopt"].endswith("the smoothest trajectory that meets every constraint.")  # a whole sentence


def test_solve_json_reports_a_satisfied_trajectory_within_bounds(workbench, tmp_path):
    out = workbench("solve", "cyclic-square", "pseudoinverse", "--json", "--plot", str(tmp_path / "fig.png"))
    assert out.returncode == 0, out.stderr
    payload = json.loads(out.stdout)
    assert payload["status"] == "satisfied" and payload["max_error"] <= 0.01
    x = np.array(payload["x"])
    assert x.shape == (1, 4, 6) and np.all(np.abs(x) <= 1)
    task = load_task("cyclic-square")
    np.testing.assert_allclose(payload["y"][0], task.plant.fk(x[0]))
    np.testing.assert_allclose(payload["y"][0], [s.target for s in task.sequences[0].steps], atol=0.01)
    assert payload["params"]["damping"] == 0.0
    assert (tmp_path / "fig.png").stat().st_size > 10_000


def test_solve_prints_the_row_and_takes_parameters_and_task_files(workbench, tmp_path):
    path = tmp_path / "line.toml"
    path.write_text('name = "mine"\nplant = "manipulator-1"\n[[sequences]]\ntargets = [[0.3, 0.1], [0.3, "*"]]\n')
    out = workbench("solve", str(path), "pseudoinverse", "--seed", "4", "--set", "damping=0.01", "start=random")
    assert out.returncode == 0, out.stderr
    row = dict(line.split(maxsplit=1) for line in out.stdout.splitlines() if len(line.split()) > 1)
    assert row["task"] == "mine" and row["status"] == "satisfied" and row["seed"] == "4"
    assert '"damping": 0.01' in row["params"]


def test_solve_takes_set_before_the_positional_arguments(workbench):
    out = workbench(
        "solve",
        "--set",
        "damping=0.01",
        "start=random",
        "--seed",
        "4",
        "line-a",
        "pseudoinverse",
        "--set",
        "nullspace_gain=0.5",
    )
    assert out.returncode == 0, out.stderr
    row = dict(line.split(maxsplit=1) for line in out.stdout.splitlines() if len(line.split()) > 1)
    assert row["task"] == "line-a" and row["method"] == "pseudoinverse"
    assert '"damping": 0.01' in row["params"] and '"start": "random"' in row["params"]
    assert '"nullspace_gain": 0.5' in row["params"]


@pytest.mark.parametrize(
    "words",
    [
        "solve --set damping=0.05 start=random cyclic-square pseudoinverse",
        "solve cyclic-square pseudoinverse --set damping=0.05 start=random --json",
        "solve --set damping=0.05 cyclic-square pseudoinverse --set start=random",
        "solve --set=damping=0.05 start=random --json cyclic-square pseudoinverse",
        "solve cyclic-square --set damping=0.05 --set start=random pseudoinverse",
    ],
)
def test_set_takes_one_or_more_pairs_in_any_place(words):
    args = build_parser().parse_args(words.split())
    assert (args.task, args.method) == ("cyclic-square", "pseudoinverse")
    assert args.overrides == ["damping=0.05", "start=random"]


def test_describe_shows_unit_batching_known_failures_and_every_parameter(workbench):
    out = workbench("describe", "direct-inverse")
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert lines[0].startswith("direct-inverse: A network trained on pairs (c(x), x)")
    assert "unit:     epoch (what one record of its history counts)" in lines and "batched:  no" in lines
    control = " ".join(out.stdout[out.stdout.index("control:") :].split("class:")[0].split())
    assert control == f"control: {get('direct-inverse').control}"  # wrapped to the terminal's width
    assert "  cyclic-square: not_satisfied (max error 0.0725 to 0.217)" in lines
    failure = lines.index("  cyclic-square: not_satisfied (max error 0.0725 to 0.217)")
    assert lines[failure + 1].startswith("      excess degrees of freedom: the network answers the mean")
    samples = lines.index("  samples (int, default 2000)")
    assert lines[samples + 1] == "      Training pairs (c(x), x), >= 2."
    for line in (
        "  hidden (JSON tuple[int, ...], default [32, 32, 32])",
        "  optimizer (lbfgs | adam, default lbfgs)",
        "  learning_rate (float | none, default none)",
    ):
        assert line in lines
    learner = workbench("describe", "sequential-network").stdout
    assert (
        "batched:  yes" in learner
        and "control:  no (compared on its merits)" in learner
        and "\nRecall:\n  recall_feedback (target | sensed, default target)\n" in learner
    )
    assert "  warm_start (bool, default false)\n      Continue from the network" in learner


def test_describe_loads_a_method_file_as_check_does(workbench):
    for args in (
        ("describe", "damped-least-squares", "--load", "examples/damped_least_squares.py"),
        ("--load", "examples/damped_least_squares.py", "describe", "damped-least-squares"),
    ):
        out = workbench(*args, cwd=ROOT)
        assert out.returncode == 0, out.stderr
        assert "  damping (float, default 0.05)\n      The damping factor, > 0" in out.stdout


def help_examples(capture) -> dict[str, list[str]]:
    """Per command ("" for the top level), the example command lines its --help shows."""
    examples = {}
    for command in EXAMPLES:
        with pytest.raises(SystemExit) as exit:
            build_parser().parse_args([command, "--help"] if command else ["--help"])
        assert exit.value.code == 0
        shown = capture.readouterr().out.split("\nexamples:\n")[1]
        examples[command] = [line.strip() for line in shown.splitlines() if line.startswith("  workbench ")]
    return examples


@pytest.mark.slow  # about 30 s quiet: every example of every help, a check of all tasks among them
def test_every_help_shows_examples_and_each_one_works(workbench, capfd, tmp_path):
    examples = help_examples(capfd)
    commands = set(EXAMPLES) - {""}

    def command(line: str) -> str:
        return next(word for word in shlex.split(line, comments=True) if word in commands)

    assert sorted(map(command, examples[""])) == sorted(commands)  # the top level: one for each command
    assert all(examples[c] and {command(line) for line in examples[c]} == {c} for c in commands)
    (tmp_path / "examples").symlink_to(ROOT / "examples")
    ran = set()
    for line in dict.fromkeys(line for lines in examples.values() for line in lines):
        words = shlex.split(line, comments=True)
        build_parser().parse_args(words[1:])  # every example parses (a bad one exits)
        if command(line) == "run" and "--seeds" not in words:  # a whole study takes minutes: parsed only
            continue
        out = workbench(*words[1:], cwd=tmp_path)
        assert out.returncode == 0 and "error" not in out.stderr, (line, out.stderr)
        ran.add(command(line))
    assert ran == commands
    assert (tmp_path / "results" / "quick" / "summary.md").exists() and (tmp_path / "cyclic-square.png").exists()


@pytest.mark.parametrize(
    "args, words",
    [
        (("solve", "no-such-task", "pseudoinverse"), "unknown task 'no-such-task'"),
        (("solve", "cyclic-square", "no-such-method"), "unknown method 'no-such-method'"),
        (("describe", "no-such-method"), "unknown method 'no-such-method'"),
        (("describe",), "required: method"),
        (("solve", "cyclic-square", "pseudoinverse", "--set", "damping"), "--set expects KEY=VALUE"),
        (("solve", "cyclic-square", "pseudoinverse", "--set", "damping=x"), "damping must be float"),
        (("solve", "missing.toml", "pseudoinverse"), "does not exist"),
        (("solve",), "required"),
        (("frobnicate",), "invalid choice"),
    ],
)
def test_user_errors_are_one_line_with_status_2(workbench, args, words):
    out = workbench(*args)
    assert out.returncode == 2
    assert out.stderr.count("\n") == 1 and words in out.stderr, out.stderr
    assert "Traceback" not in out.stderr and out.stdout == ""


@pytest.mark.parametrize(
    "args, words",
    [
        (("solve", "no-such-task", "pseudoinverse"), "unknown task 'no-such-task'"),  # the workbench's own check
        (("frobnicate",), "invalid choice"),  # the parser's
    ],
)
def test_the_real_command_exits_with_status_2_and_one_line(args, words):
    out = real_workbench(*args)
    assert out.returncode == 2
    assert out.stderr.count("\n") == 1 and words in out.stderr, out.stderr
    assert "Traceback" not in out.stderr and out.stdout == ""


def test_a_malformed_task_file_is_one_line(workbench, tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text('name = "bad"\nplant = "manipulator-1"\n[[sequences]]\ntargets = [[0.1, "x"]]\n')
    out = workbench("solve", str(path), "pseudoinverse")
    assert out.returncode == 2 and "targets[0][1] must be a number or '*'" in out.stderr
    assert out.stderr.count("\n") == 1


def test_version_and_a_closed_pipe_end_quietly():
    version = subprocess.run(
        [sys.executable, "-m", "workbench", "--version"], capture_output=True, text=True, timeout=60
    )
    assert version.returncode == 0 and version.stdout.startswith("workbench ")
    reader = subprocess.Popen([sys.executable, "-c", "pass"], stdin=subprocess.PIPE)  # reads nothing
    reader.wait(timeout=60)  # the pipe's read end is closed now: every write to it fails
    listing = subprocess.run(
        [sys.executable, "-m", "workbench", "list"], stdout=reader.stdin, stderr=subprocess.PIPE, text=True, timeout=60
    )
    assert listing.returncode == 0 and listing.stderr == "", listing.stderr


MINE = 'name = "{name}"\nplant = "manipulator-1"\n[[sequences]]\ntargets = [[0.3, 0.1], [0.35, 0.0]]\n'


def test_a_study_takes_task_files_keyed_by_their_task_names(tmp_path):
    from workbench.running.catalogue import load_study
    from workbench.running.study import cells
    from workbench.running.study_runner import select_tasks

    (tmp_path / "mine.toml").write_text(MINE.format(name="mine"))
    study = load_study("compare")
    tasks, files = select_tasks(study, ["line-a", str(tmp_path / "mine.toml"), "cyclic-square"])
    assert tasks == ["cyclic-square", "line-a", "mine"] and files == {"mine": str(tmp_path / "mine.toml")}
    grid = cells(study, [spec for spec in study.specs("pseudoinverse")], tasks, 1, files=files)
    assert [(c.task, c.source) for c in grid] == [
        ("cyclic-square", "cyclic-square"),
        ("line-a", "line-a"),
        ("mine", str(tmp_path / "mine.toml")),
    ]


@pytest.mark.parametrize("name, words", [("line-a", "a task of study 'compare'"), ("ur5-square", "a registered task")])
def test_a_task_file_whose_name_clashes_is_refused_in_one_line(workbench_main, tmp_path, name, words):
    (tmp_path / "mine.toml").write_text(MINE.format(name=name))
    ran = workbench_main(
        "run", "compare", "--tasks", f"cyclic-square,{tmp_path / 'mine.toml'}", "--out", str(tmp_path / "out")
    )
    assert ran.returncode == 2 and ran.stderr.count("\n") == 1 and not (tmp_path / "out").exists()
    assert f"names its task {name!r}, as {words} is named" in ran.stderr


@pytest.mark.slow
def test_run_compare_on_a_task_file_of_ones_own(workbench_main, tmp_path):
    """docs/studies.md, "A study on your own tasks": rows, tasks.json and figures under the task's name."""
    import pandas as pd

    (tmp_path / "mine.toml").write_text(MINE.format(name="mine"))
    ran = workbench_main(
        "run", "compare", "--seeds", "1", "--workers", "1", "--quiet", "--methods", "pseudoinverse",
        "--tasks", "toy-linear,mine.toml", "--out", "out", cwd=tmp_path,
    )  # fmt: skip
    assert ran.returncode == 0, ran.stderr
    rows = pd.read_csv(tmp_path / "out" / "results.csv")
    assert sorted(rows.task) == ["mine", "toy-linear"] and set(rows.status) == {"satisfied"}
    assert set(json.loads((tmp_path / "out" / "tasks.json").read_text())["tasks"]) == {"mine", "toy-linear"}
    assert (tmp_path / "out" / "figures" / "postures" / "mine.png").exists()
