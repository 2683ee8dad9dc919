"""Every shell and Python example in README.md and docs/*.md runs, so that the documentation cannot
drift from the code (issue 29): one test per fenced block, parsed by Sybil.

- ```` ```python ```` blocks run in one namespace per page, in order, in this process, with the
  method registry restored afterwards (a block that registers a method registers it for its page
  alone).
- ```` ```bash ````, ```` ```sh ````, ```` ```shell ```` and ```` ```console ```` blocks run each
  command in a fresh temporary folder: a ``workbench`` command in this process
  (:func:`workbench.cli.main` through conftest's ``workbench_main``: its exit status and what it
  writes to file descriptors 1 and 2, C libraries' writes included, with a plain interpreter's
  warning filters and the registry of before the command, as the real command starts afresh;
  this saves each command the interpreter's start-up and imports, about 2 s of CPU), any other
  (``python``) in a subprocess of this interpreter, the repository's code first on
  ``PYTHONPATH``. The folder holds what the examples name:
  ``examples/`` (the repository's, linked) and ``my-task.toml`` (the "Task files" example of
  docs/tasks.md, so that example is checked too). A ``# comment`` ends a line, a trailing ``\\``
  continues it, ``A && B`` runs B only after A succeeded; pipes, redirections and ``;`` are
  refused rather than half-supported. A ``console`` block's commands start with ``$ ``, and the
  lines after one are its expected output (its stdout, then its stderr; ``...`` stands for any
  text). Each shell block runs on its own: it makes whatever files its later lines read.
- A command that exits with another status than 0 fails its test with its output. A block
  meant to fail says so first, ``<!-- exit-status: 2 -->``: each of its commands must exit with
  that status.
- ``<!-- skip: next "reason" -->`` (Sybil's) before a block leaves it out, with the reason shown
  as the test's skip reason: the install and the whole-suite commands, which CI (.ci/run) runs
  anyway, and the few that cannot run here. The reason is written next to each marker.

A block that runs a study (``workbench run``, however shortened) is marked ``slow``: the
default ``python -m pytest`` leaves it out and ``.ci/run``'s ``python -m pytest -m slow`` runs it
(the three that are not skipped took 290 of the module's 413 s of ``--durations`` on a loaded
machine, 2026-12-24, about 75 s on two quiet cores); every other block runs by default.

Long runs are shortened here, not in the pages, so that every page shows exactly what a user
types: a grid study's ``workbench run STUDY`` gets ``--seeds 1 --workers 1`` appended and, where
the command names none, ``--tasks`` the study's first task and ``--methods pseudoinverse`` (one
row or two need no second process; the pools have tests of their own); a paper study, or the
paper suite, gets ``--quick --seeds 1`` (the reduced size their own tests run). Appended options
win over the typed ones (argparse keeps the last), and every other word runs as written: the
study's name, ``--out``, ``--dask``, the tasks and methods it names, ``report`` and ``plot``.
``WORKBENCH_DOCS_FULL=1`` runs the commands unshortened (a compare study alone then takes about 6
minutes). The alternative, a shortening variable read by the workbench itself, would put a
test-only knob in the product and make the command a user types behave differently from the one
the tests run; the pages' own commands reading ``${SEEDS:-10}`` would make them harder to read.

Why a test module and not Sybil's ``pytest_collect_file`` hook: ``testpaths`` is ``tests`` and
the pages live outside it, so the hook would need a conftest.py at the repository's root and the
pages on ``testpaths``; and Sybil's items of one page share one namespace in one process, which
pytest-xdist's scheduling does not promise (it may send a page's blocks to two workers). Here
each test re-parses its page and evaluates, in order, everything before its block that its block
depends on (the page's skip markers; for a Python block, the Python blocks before it), so a test
gives the same result alone, under ``-n auto`` with any distribution, with ``-n 0`` and with
``-p no:xdist``; no test needs an ``xdist_group``.
"""

from __future__ import annotations

import os
import re
import shlex
import shutil
import subprocess
import sys
import unittest
from collections.abc import Callable
from pathlib import Path
from unittest import mock

import pytest
from shared import Ran, isolated_plugins

# Sybil comes with the test extra (pip install -e ".[test]"); a venv installed before it was added
# skips these examples, saying so, instead of stopping the whole collection.
pytest.importorskip("sybil", reason="the docs examples need Sybil: pip install -e '.[test]'")

from sybil import Example, Region, Sybil  # noqa: E402
from sybil.evaluators.doctest import DocTestEvaluator  # noqa: E402
from sybil.evaluators.python import PythonEvaluator  # noqa: E402
from sybil.example import NotEvaluated, SybilFailure
from sybil.parsers.markdown import CodeBlockParser, PythonCodeBlockParser, SkipParser

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
SHELLS = ("bash", "sh", "shell", "console")
FULL = os.environ.get("WORKBENCH_DOCS_FULL", "") not in ("", "0")
"""``WORKBENCH_DOCS_FULL=1``: run the pages' commands as written, none shortened."""

TIMEOUT = 1800.0
"""Seconds before a hanging subprocess (a ``python`` command) is stopped: a guard against a hang,
far above any command's time; no result depends on it. (A ``workbench`` command runs in this
process, where a full-size compare study takes about 6 minutes.)"""

FOLDER = "_docs_folder"
"""The name of a test's working folder in its page's namespace."""

WORKBENCH = "_docs_workbench"
"""The name of a test's in-process ``workbench`` (conftest's ``workbench_main``) in its page's
namespace."""

WorkbenchMain = Callable[..., Ran]
"""``workbench_main``: ``workbench ARGS`` run in this process, ``cwd`` its working folder."""

EXIT_STATUS = re.compile(r"<!--\s*exit-status:\s*(\d+)\s*-->\s*\Z")
"""``<!-- exit-status: N -->`` right before a shell block: each of its commands exits with N."""


class ShellEvaluator:
    """Runs a shell block's commands (see the module's docstring); a failure is the text returned."""

    def __call__(self, example: Example) -> str | None:
        marker = EXIT_STATUS.search(example.document.text, 0, example.start)
        status = int(marker.group(1)) if marker else 0
        folder: Path = example.namespace[FOLDER]
        workbench: WorkbenchMain = example.namespace[WORKBENCH]
        console = example.region.lexemes["arguments"] == "console"
        for line, expected in commands(example.parsed, console):
            for words in split_and(line):
                ran = run_command(words, folder, workbench)
                output = ran.stdout + ran.stderr
                if ran.returncode != status:
                    return f"$ {line}\nexit status {ran.returncode}, expected {status}; its output:\n{output}"
            if expected is not None and not matches(expected, output):
                return f"$ {line}\nprinted:\n{output}\nexpected:\n{expected}"
        return None


SHELL = ShellEvaluator()
SYBIL = Sybil(
    parsers=[PythonCodeBlockParser(), *(CodeBlockParser(language, SHELL) for language in SHELLS), SkipParser()],
    path=str(ROOT),
    patterns=["*.md"],
)


def is_python(region: Region) -> bool:
    return isinstance(region.evaluator, PythonEvaluator | DocTestEvaluator)


def is_code(region: Region) -> bool:
    return is_python(region) or region.evaluator is SHELL


class WhatTheBlockNeeds:
    """Pushed first on the stack of a test's page, so tried after Sybil's skip markers: the block
    under test and, for a Python block, the Python blocks before it run (``NotEvaluated``: their
    own evaluator runs them); the page's other blocks are passed over (``None``)."""

    def __init__(self, target: Region) -> None:
        self.target = target

    def __call__(self, example: Example) -> None:
        region = example.region
        if region is self.target or not is_code(region) or (is_python(region) and is_python(self.target)):
            raise NotEvaluated()
        return None


def commands(source: str, console: bool) -> list[tuple[str, str | None]]:
    """The block's commands, each with its expected output (``console`` blocks; else ``None``):
    continuation lines joined, comment-only and blank lines dropped."""
    lines = source.replace("\\\n", " ").splitlines()
    if not console:
        return [(line.strip(), None) for line in lines if line.strip() and not line.strip().startswith("#")]
    out: list[tuple[str, list[str]]] = []
    for line in lines:
        if line.startswith("$ "):
            out.append((line[2:].strip(), []))
        elif out:
            out[-1][1].append(line)
        elif line.strip():
            raise ValueError(f"a console block starts with a '$ ' command, not {line!r}")
    return [(command, "\n".join(shown).strip("\n") or None) for command, shown in out]


def without_comment(line: str) -> str:
    """``line`` without its ``# comment``: from a ``#`` that starts a word outside quotes, as in a
    shell (``shlex`` would also end the line at a ``#`` inside a word)."""
    quote, escaped = None, False
    for place, char in enumerate(line):
        if escaped:
            escaped = False
        elif char == "\\" and quote != "'":
            escaped = True
        elif quote:
            quote = None if char == quote else quote
        elif char in "'\"":
            quote = char
        elif char == "#" and (place == 0 or line[place - 1].isspace()):
            return line[:place]
    return line


def split_and(line: str) -> list[list[str]]:
    """The commands of a line, split at ``&&``, its ``# comment`` dropped."""
    lexer = shlex.shlex(without_comment(line), posix=True, punctuation_chars=True)
    lexer.whitespace_split, lexer.commenters = True, ""
    groups: list[list[str]] = [[]]
    for token in lexer:
        if token == "&&":
            groups.append([])
        elif token and set(token) <= set("();<>|&"):
            raise ValueError(f"{line!r}: the docs' test runs plain commands and '&&' only, not {token!r}")
        else:
            groups[-1].append(token)
    if not all(groups):
        raise ValueError(f"{line!r}: an empty command")
    return groups


def matches(expected: str, output: str) -> bool:
    """``output`` is ``expected``, where ``...`` stands for any text (across lines too)."""
    pattern = ".*?".join(re.escape(part) for part in expected.strip().split("..."))
    return re.fullmatch(pattern, output.strip(), re.S) is not None


def shortened(words: list[str]) -> list[str]:
    """A ``workbench run STUDY`` command with the options that shorten it (the module's
    docstring) appended; any other command as it is. Unchanged under ``WORKBENCH_DOCS_FULL``."""
    if FULL or words[:1] != ["workbench"]:
        return words
    rest = words[1:]
    while rest and rest[0].startswith("-"):  # global options: --load FILE (or --load=FILE)
        rest = rest[2:] if rest[0] == "--load" else rest[1:]
    if rest[:1] != ["run"] or len(rest) < 2:
        return words
    from workbench.running.catalogue import load_study

    study, options = load_study(rest[1]), rest[2:]
    if not hasattr(study, "tasks"):  # a paper study or the paper suite: no grid
        return [*words, "--quick", "--seeds", "1"]
    extra = ["--seeds", "1", "--workers", "1"]
    if not any(word == "--tasks" or word.startswith("--tasks=") for word in options):
        extra += ["--tasks", study.tasks[0]]
    if not any(word == "--methods" or word.startswith("--methods=") for word in options):
        extra += ["--methods", "pseudoinverse"]
    return [*words, *extra]


def run_command(words: list[str], folder: Path, workbench: WorkbenchMain) -> Ran | subprocess.CompletedProcess:
    """``words`` run in ``folder`` (leading ``NAME=VALUE`` words set the environment), shortened:
    ``workbench`` in this process (``workbench``, conftest's ``workbench_main``), ``python`` as a
    subprocess of this interpreter, the repository's code first on the path."""
    env = dict(os.environ)
    while words and re.fullmatch(r"[A-Za-z_]\w*=.*", words[0]):
        key, _, value = words[0].partition("=")
        env[key] = value
        words = words[1:]
    words = shortened(words)
    if words[0] == "workbench":
        with mock.patch.dict(os.environ, env):
            return workbench(*words[1:], cwd=folder)
    env["PATH"] = os.pathsep.join([str(Path(sys.executable).parent), env.get("PATH", "")])
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(ROOT), env.get("PYTHONPATH", "")]))
    if words[0] == "python":
        words = [sys.executable, *words[1:]]
    elif shutil.which(words[0], path=env["PATH"]) is None:
        raise ValueError(f"{words[0]!r} is not a command here")
    return subprocess.run(words, cwd=folder, env=env, capture_output=True, text=True, timeout=TIMEOUT)


def task_file_example() -> str:
    """The "Task files" example of docs/tasks.md: the task file the pages call ``my-task.toml``."""
    text = (ROOT / "docs" / "tasks.md").read_text(encoding="utf-8")
    section = text.split("\n## Task files\n", 1)[1]
    return re.search(r"^```toml\n(.*?)^```", section, re.S | re.M).group(1)


def working_folder(folder: Path) -> Path:
    """``folder`` with what the pages' commands read: ``examples/`` and ``my-task.toml``."""
    (folder / "examples").symlink_to(ROOT / "examples", target_is_directory=True)
    (folder / "my-task.toml").write_text(task_file_example(), encoding="utf-8")
    return folder


def runs_a_study(example: Example) -> bool:
    """Whether a shell block runs a study (``workbench run``, global options before it or not)."""
    if example.region.evaluator is not SHELL:
        return False
    console = example.region.lexemes["arguments"] == "console"
    for line, _ in commands(example.parsed, console):
        for words in split_and(line):
            rest = words[1:] if words[:1] == ["workbench"] else []
            while rest and rest[0].startswith("-"):
                rest = rest[2:] if rest[0] == "--load" else rest[1:]
            if rest[:1] == ["run"]:
                return True
    return False


def examples() -> list:
    """One ``pytest.param`` per Python or shell block of every page, its id the page and line; a
    block that runs a study marked ``slow`` (see the module's docstring)."""
    params = []
    for page in PAGES:
        for index, example in enumerate(SYBIL.parse(page).examples()):
            if is_code(example.region):
                name = f"{page.relative_to(ROOT).as_posix()}:{example.line}"
                marks = [pytest.mark.slow] if runs_a_study(example) else []
                params.append(pytest.param(page, index, id=name, marks=marks))
    return params


@pytest.mark.parametrize("page, index", examples())
def test_example(page: Path, index: int, tmp_path, monkeypatch, workbench_main):
    document = SYBIL.parse(page)
    found = list(document.examples())
    target = found[index]
    document.push_evaluator(WhatTheBlockNeeds(target.region))
    document.namespace.update({FOLDER: working_folder(tmp_path), WORKBENCH: workbench_main, "__name__": "__docs__"})
    monkeypatch.chdir(tmp_path)
    with isolated_plugins(monkeypatch):
        for example in found[:index]:
            try:
                example.evaluate()
            except unittest.SkipTest:
                pass  # a skipped block before this one
        try:
            target.evaluate()
        except unittest.SkipTest as skip:
            pytest.skip(f"{page.relative_to(ROOT).as_posix()}:{target.line}: {skip}")
        except SybilFailure as failure:  # a shell block's: the command and its output say it all
            pytest.fail(f"{page.relative_to(ROOT).as_posix()}:{target.line}:\n{failure.result}", pytrace=False)


def test_every_page_has_its_examples_and_every_marker_its_place_and_reason():
    """The pages' shell and Python blocks are found (a TOML or plain block is none), every skip
    marker gives a reason, and every exit-status marker stands right before a shell block."""
    counted = {page.relative_to(ROOT).as_posix(): 0 for page in PAGES}
    for param in examples():
        counted[param.values[0].relative_to(ROOT).as_posix()] += 1
    assert counted["README.md"] >= 5 and counted["docs/usage.md"] >= 2 and counted["docs/adding-a-method.md"] >= 2
    assert counted["docs/tasks.md"] == 1  # its blocks are TOML but for `workbench robots`
    for page in PAGES:
        text = page.read_text(encoding="utf-8")
        for marker in re.finditer(r"<!--\s*skip:\s*(\w+)(.*?)-->", text, re.S):
            assert marker.group(1) == "end" or marker.group(2).strip(), (
                f"{page.name}: {marker.group(0)} gives no reason"
            )
        shells = "|".join(SHELLS)
        for marker in re.finditer(r"<!--\s*exit-status:.*?-->", text):
            assert re.match(rf"\s*```({shells})\n", text[marker.end() :]), (
                f"{page.name}: {marker.group(0)} is not before a shell block"
            )


@pytest.mark.parametrize(
    "words, extra",
    [
        (["workbench", "list"], []),
        (
            ["workbench", "run", "compare"],
            ["--seeds", "1", "--workers", "1", "--tasks", "cyclic-square", "--methods", "pseudoinverse"],
        ),
        (
            ["workbench", "run", "compare", "--tasks", "two-arm", "--methods", "trajopt"],
            ["--seeds", "1", "--workers", "1"],
        ),
        (["workbench", "--load", "x.py", "run", "paper-fig9", "--seeds", "20"], ["--quick", "--seeds", "1"]),
        (["python", "-m", "pytest"], []),
    ],
)
def test_a_study_command_is_shortened_by_appended_options(words, extra, monkeypatch):
    monkeypatch.setattr(sys.modules[__name__], "FULL", False)
    assert shortened(words) == [*words, *extra]
    monkeypatch.setattr(sys.modules[__name__], "FULL", True)
    assert shortened(words) == words


def test_commands_are_split_at_comments_continuations_and_and():
    source = (
        'pip install "torch==2.13.0" -e ".[test]" && workbench run compare  # two\n'
        "\n# only a comment\nworkbench a \\\n  b\n"
    )
    lines = commands(source, console=False)
    assert [line for line, _ in lines] == [
        'pip install "torch==2.13.0" -e ".[test]" && workbench run compare  # two',
        "workbench a    b",
    ]
    assert split_and(lines[0][0]) == [
        ["pip", "install", "torch==2.13.0", "-e", ".[test]"],
        ["workbench", "run", "compare"],
    ]
    assert split_and("workbench a docs/t.md#x '#y' \\#z # a comment's end") == [
        ["workbench", "a", "docs/t.md#x", "#y", "#z"]
    ]
    with pytest.raises(ValueError, match=re.escape("not '|'")):
        split_and("workbench list | head")
    assert commands("$ workbench x\nworkbench: error: ...\n$ workbench y\n", console=True) == [
        ("workbench x", "workbench: error: ..."),
        ("workbench y", None),
    ]
    assert matches("error: unknown method 'm'; available: ...", "error: unknown method 'm'; available: a, b\n")
    assert not matches("error: unknown task", "error: unknown method")
