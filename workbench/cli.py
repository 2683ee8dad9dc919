"""The workbench command line: list, robots, describe, solve, check, run, report, plot and animate.

``workbench list`` shows methods, tasks and studies, one line each; ``workbench describe METHOD``
a method's parameters (type, default, description), unit and known failures. ``workbench solve
TASK METHOD`` solves a standard task (or a task file) and prints the result row; ``--json`` prints
one JSON object with every result column, ``x`` (per sequence, per step, the articulatory vector),
``y`` (the achieved target-space vectors) and ``history`` (its records as the workbench evaluated
them); ``--plot FILE`` draws the postures, ``--animate FILE`` animates them
(:mod:`workbench.reports.animation`; ``workbench animate DIR`` does so from a study folder).
``workbench check METHOD`` runs the conformance checks
(:mod:`workbench.testing`) on its defaults, or on the configuration ``--set KEY=VALUE ...`` gives,
as a pass/fail table. A user error prints one line on stderr and exits
with status 2.
"""

from __future__ import annotations

import argparse
import errno
import json
import math
import os
import re
import sys
from collections.abc import Iterator
from contextlib import contextmanager, redirect_stdout
from typing import Any

import numpy as np

from workbench.errors import WorkbenchError

DESCRIPTION = """\
Redundant-manipulator tasks solved by several methods behind one interface (M. I. Jordan's 1988
sequential network beside classical solvers), measured the same way: solve a task with a method,
run studies (tasks x methods x seeds) into tables, summaries and figures, and reproduce the
paper's simulations."""

EXAMPLES = {
    "": """\
  workbench list                                      # methods, tasks and studies
  workbench robots                                    # the robots a task file's plant may name
  workbench describe pseudoinverse                    # a method's parameters and known failures
  workbench solve cyclic-square pseudoinverse --set damping=0.05
  workbench check jacobian-transpose --tasks line-a,two-arm
  workbench run compare --seeds 1 --tasks toy-linear --methods pseudoinverse --out results/quick
  workbench report results/quick                      # summary.md again, from the folder
  workbench plot results/quick                        # the figures again, from the folder
  workbench animate results/quick                     # the arm moving, one GIF per task

'workbench COMMAND --help' shows a command's options and more examples.""",
    "list": """\
  workbench list
  workbench --load examples/damped_least_squares.py list   # with the methods a file registers""",
    "robots": """\
  workbench robots                                    # the repository's robots, and example-robot-data's
  pip install -e '.[robots]' && workbench robots      # with the extra: erd:panda, erd:ur5, ...""",
    "describe": """\
  workbench describe pseudoinverse
  workbench describe sequential-network
  workbench describe damped-least-squares --load examples/damped_least_squares.py   # your own method""",
    "solve": """\
  workbench solve cyclic-square pseudoinverse --plot cyclic-square.png
  workbench solve two-arm pseudoinverse --seed 3 --set damping=0.05 start=random --json
  workbench solve --set damping=0.05 --set start=random cyclic-square pseudoinverse""",
    "check": """\
  workbench check pseudoinverse --tasks toy-linear,line-a
  workbench check pseudoinverse --set damping=1e-3 --tasks line-a   # a configuration, not the defaults
  workbench check damped-least-squares --load examples/damped_least_squares.py""",
    "run": """\
  workbench run compare --seeds 1 --tasks toy-linear --methods pseudoinverse --out results/quick
  workbench run compare --out results/compare         # every method on every task, 10 seeds: minutes
  workbench run paper --quick --out results/paper     # the paper's simulations, reduced size""",
    "report": """\
  workbench report results/quick                      # after 'workbench run ... --out results/quick'""",
    "plot": """\
  workbench plot results/quick                        # after 'workbench run ... --out results/quick'""",
    "animate": """\
  workbench animate results/quick                     # after 'workbench run ... --out results/quick'
  workbench animate results/quick --task toy-linear --method pseudoinverse --seed 0 --out toy.gif""",
}
"""Per command ("" for ``workbench`` itself), the examples its ``--help`` ends with; the tests run
every one that is quick and parse the others."""

MAX_PAPER_SEEDS = 1000
"""The most seeds ``workbench run`` takes for a paper study: a seed of one takes seconds to
minutes, so a thousand is hours, and more is a typo (a grid study's ``--seeds`` is checked by
:func:`workbench.running.study_runner.run_study`)."""

WRITE_ERRNOS = frozenset({errno.ENOSPC, errno.EDQUOT, errno.EACCES, errno.EROFS, errno.EPERM})
"""The :class:`OSError` numbers that are the machine's answer to writing a file (a full disk or
quota, no permission, a read-only file system), not a bug: :func:`main` says them in one line,
naming the file, with status 2. Any other :class:`OSError` is a bug and keeps its traceback."""


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line on stderr and exit status 2, and whose
    ``--set`` takes one or more ``KEY=VALUE`` words (:func:`_one_pair_per_set`)."""

    words: list[str] = []  # the words being parsed, for error()

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"workbench: error: {message}{_list_hint(message, self.words)} (see 'workbench --help')\n")

    def parse_known_args(self, args=None, namespace=None):  # type: ignore[override]
        words = sys.argv[1:] if args is None else list(args)
        _Parser.words = words
        return super().parse_known_args(_one_pair_per_set(words), namespace)


LISTS = ("--tasks", "--methods")
"""The options that take several names: comma-separated (``--tasks a,b``), never space-separated,
since a name list that took the next words would take a positional argument after it as one
more name (``workbench check --tasks line-a two-arm pseudoinverse``)."""


def _list_hint(message: str, words: list[str]) -> str:
    """For words left over after one of :data:`LISTS` (``--tasks a b``), how to give several."""
    if message.startswith("unrecognized arguments") and any(w.split("=")[0] in LISTS for w in words):
        return "; --tasks and --methods take comma-separated names: --tasks a,b"
    return ""


def _one_pair_per_set(words: list[str]) -> list[str]:
    """``--set a=1 b=2`` as ``--set a=1 --set b=2``: every further ``KEY=VALUE`` word after a
    ``--set`` and its pair gets a ``--set`` of its own, so that ``--set`` (one pair per use) also
    takes several, and the first word that is not a pair (a positional argument, an option) ends
    them: the positional arguments may come before or after."""
    out: list[str] = []
    more = False  # the last word was a --set's pair: a pair after it is one more
    for word in words:
        pair = "=" in word and not word.startswith("-")
        if more and pair:
            out.append("--set")
        more = (pair and (more or out[-1:] == ["--set"])) or word.startswith("--set=")
        out.append(word)
    return out


def _command(commands, name: str, text: str) -> argparse.ArgumentParser:
    """A subcommand whose ``--help`` ends with its :data:`EXAMPLES`."""
    return commands.add_parser(
        name,
        help=text,
        description=text[0].upper() + text[1:] + ".",
        epilog="examples:\n" + EXAMPLES[name],
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="workbench",
        description=DESCRIPTION,
        epilog="examples:\n" + EXAMPLES[""],
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {_version()}")
    parser.add_argument(
        "--load",
        metavar="MODULE_OR_FILE",
        action="append",
        default=[],
        help="import a module or .py file first, so that the methods it registers exist",
    )
    commands = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    _command(commands, "list", "methods, tasks and studies, one line each")
    _command(commands, "robots", "the robots a task file's plant may name, with their DOF and endpoint frames")
    describe = _command(commands, "describe", "a method's parameters (type, default, meaning), unit and known failures")
    describe.add_argument("method", help="a registered method name (with --load FILE for your own)")
    solve = _command(commands, "solve", "solve one task with one method and print the result row")
    solve.add_argument("task", help="a standard task name or a task file (.toml)")
    solve.add_argument("method", help="a registered method name")
    solve.add_argument("--seed", type=int, default=0, metavar="N", help="random seed (default 0)")
    solve.add_argument(
        "--set",
        dest="overrides",
        metavar="KEY=VALUE",
        action="append",
        default=[],
        help="a method parameter (see 'workbench describe METHOD'); repeat it, or give several "
        "after one --set: --set damping=0.05 start=random",
    )
    solve.add_argument("--json", action="store_true", help="print one JSON object with x and y")
    solve.add_argument(
        "--drift", action="store_true", help="perform cyclic sequences again to measure drift (as studies do)"
    )
    solve.add_argument("--plot", metavar="FILE", help="draw the postures to FILE (.png, .svg, .pdf)")
    solve.add_argument(
        "--animate", metavar="FILE", help="animate the arm through the sequence to FILE (.gif; .mp4 with ffmpeg)"
    )
    solve.add_argument(
        "--record-every",
        type=int,
        default=1,
        metavar="K",
        help="keep every K-th intermediate history record (default 1)",
    )
    check = _command(commands, "check", "run the conformance checks on a method and print a pass/fail table")
    check.add_argument("method", help="a registered method name (with --load FILE for your own)")
    check.add_argument(
        "--set",
        dest="overrides",
        metavar="KEY=VALUE",
        action="append",
        default=[],
        help="check this configuration, not the defaults: a method parameter, as 'workbench solve' takes it; "
        "repeat it, or give several after one --set",
    )
    check.add_argument(
        "--tasks", type=_names, metavar="A,B", help="comma-separated task names or files (default: every standard task)"
    )
    run = _command(commands, "run", "run (or resume) a study: CSV tables, summary.md and figures")
    run.add_argument("study", help="a study name (see 'workbench list')")
    run.add_argument("--out", metavar="DIR", help="output folder (default: results/STUDY)")
    run.add_argument("--seeds", type=int, metavar="N", help="number of seeds (default: the study's)")
    run.add_argument("--methods", type=_names, metavar="A,B", help="comma-separated method names or labels")
    run.add_argument(
        "--tasks",
        type=_names,
        metavar="A,B",
        help="comma-separated task names of the study, or task files (.toml) of your own, keyed by their task names",
    )
    run.add_argument(
        "--workers",
        type=int,
        default=os.cpu_count() or 1,
        metavar="N",
        help="local worker processes; for the paper suite, studies run side by side (default: one per CPU core)",
    )
    run.add_argument("--dask", metavar="ADDRESS", help="a Dask scheduler tcp://host:port, or 'local'")
    run.add_argument("--time-limit", type=float, metavar="SECONDS", help="seconds per row (default: the study's)")
    run.add_argument("--fresh", action="store_true", help="discard earlier rows in DIR instead of resuming")
    run.add_argument(
        "--recompute-changed",
        action="store_true",
        help="resuming, compute again the rows of DIR whose task file or method version changed (else refused)",
    )
    run.add_argument(
        "--wait", action="store_true", help="if another run is writing DIR, wait for it to end instead of refusing"
    )
    run.add_argument("--quiet", action="store_true", help="no progress on stderr")
    run.add_argument(
        "--animate", action="store_true", help="grid studies: also write DIR/animations/<task>.gif (seconds per task)"
    )
    run.add_argument(
        "--record-every",
        type=int,
        metavar="K",
        help="keep every K-th intermediate history record (default: the study's, 1)",
    )
    run.add_argument(
        "--quick",
        action="store_true",
        help="paper studies only: reduced size (fewer trials and starts), as the tests run them",
    )
    animate = _command(commands, "animate", "animate each task of a study folder: the methods side by side")
    animate.add_argument("folder", metavar="DIR", help="a study folder that 'workbench run' wrote")
    animate.add_argument(
        "--task", metavar="T", help="only this task: a name, or the task file the study ran (default: every task)"
    )
    animate.add_argument("--method", metavar="M", help="only this method (a label or method name; default: all)")
    animate.add_argument("--seed", type=int, metavar="S", help="this seed (default: each method's representative)")
    animate.add_argument("--out", metavar="PATH", help="the file, for one task (default: DIR/animations/<task>.gif)")
    for command in (describe, solve, run, check):  # --load after the command too, as in 'workbench check M --load FILE'
        command.add_argument(
            "--load",
            dest="load_after",
            metavar="MODULE_OR_FILE",
            action="append",
            default=[],
            help="import a module or .py file first (as the global --load)",
        )
    for name, text in (
        ("report", "rebuild summary.md of a study folder, and its CSV exports, from its files"),
        ("plot", "rebuild the figures of a study folder from its files"),
    ):
        _command(commands, name, text).add_argument(
            "folder", metavar="DIR", help="a study folder that 'workbench run' wrote"
        )
    return parser


def _version() -> str:
    """The installed distribution's version."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("edof-workbench")
    except PackageNotFoundError:
        return "unknown (not installed)"


def _names(text: str) -> list[str]:
    """``--methods`` / ``--tasks``: comma-separated names, none of them empty (an empty selection
    would select everything)."""
    names = [name.strip() for name in text.split(",")]
    if not any(names):
        raise argparse.ArgumentTypeError(f"expects comma-separated names (A,B), got {text!r}")
    if not all(names):
        raise argparse.ArgumentTypeError(f"has an empty name in {text!r}; give comma-separated names (A,B)")
    return names


def _summary(text: str | None) -> str:
    """A docstring's first paragraph on one line (what ``list`` and ``describe`` show of a method)."""
    import inspect

    return " ".join(inspect.cleandoc(text or "").split("\n\n")[0].split())


SENTENCE_END = re.compile(r"(?<=[a-z0-9)\]][.!?])\s+(?=[A-Z])")
"""Where a sentence ends: a full stop (or ! ?) after a lower-case letter, a digit or a closing
bracket, then space and a capital. So "Figs. 8-9", "eq. (8)" and "M. I. Jordan" do not end one."""


def _first_sentence(text: str) -> str:
    """The first whole sentence of a description (:data:`SENTENCE_END`), on one line: what
    ``list`` shows, never cut inside a sentence."""
    return SENTENCE_END.split(" ".join(text.split()), maxsplit=1)[0]


def cmd_list() -> int:
    """Methods, tasks, robot tasks and studies, one line each: the name and the first whole
    sentence of its description (:func:`_first_sentence`)."""
    from workbench.interface import registry
    from workbench.model.standard_tasks import load_task, robot_task_names, standard_task_names
    from workbench.running.catalogue import load_study, study_names

    print("methods:")
    for name in registry.available():
        print(f"  {name:<22} {_first_sentence(_summary(registry.get(name).__doc__))}")
    print("tasks:")
    for name in standard_task_names():
        print(f"  {name:<22} {_first_sentence(load_task(name).description)}")
    print("robot tasks:")
    for name in robot_task_names():
        print(f"  {name:<22} {_first_sentence(load_task(name).description)}")
    print("studies:")
    for name in study_names():
        print(f"  {name:<22} {_first_sentence(load_study(name).description)}")
    return 0


def cmd_robots() -> int:
    """The robots by name, one line each: the repository's (:func:`robots.available`), then with
    the optional extra example-robot-data's (:mod:`robots.example_robots`), each with its DOF,
    endpoint frames and where it is described; without the extra, one line saying how to add it."""
    import robots
    from robots import example_robots
    from robots.loading import DESCRIBED

    print('the repository\'s robots (plant = "NAME" in a task file):')
    for name in robots.available():
        robot = robots.load(name)
        source = f"robots/descriptions/{name}.urdf" if name in DESCRIBED else "built in code (robots/models.py)"
        print(f"  {name:<16} {robot.dof} DOF  {', '.join(robot.frames):<20} {source}")
    installed = example_robots.version()
    if installed is None:
        print(
            f"example-robot-data's arms ({', '.join(example_robots.names())}): not installed; "
            f"{example_robots.INSTALL} adds them"
        )
        return 0
    print(f'example-robot-data {installed} (plant = "erd:NAME"; files under {example_robots.folder()}):')
    for name in example_robots.names():
        robot, arm = robots.load(name), example_robots.description(name)
        held = f"; held: {', '.join(arm.held)}" if arm.held else ""
        print(f"  {name:<16} {robot.dof} DOF  {', '.join(robot.frames):<20} {arm.urdf} ({arm.about}{held})")
    return 0


def cmd_describe(args: argparse.Namespace) -> int:
    """A method's summary (its docstring's first paragraph), unit, batching, whether it is a
    control, known failures and parameters (:func:`workbench.interface.parameters.parameters`)."""
    import textwrap

    from workbench.interface.registry import get

    cls = get(args.method)
    print(textwrap.fill(f"{cls.name}: {_plain(_summary(cls.__doc__))}", _width(), subsequent_indent="  ") + "\n")
    print(f"unit:     {cls.unit} (what one record of its history counts)")
    print(f"batched:  {'yes (a study sends it the seeds of a task together)' if cls.batched else 'no'}")
    control = cls.control or "no (compared on its merits)"
    print(textwrap.fill(f"control:  {control}", _width(), subsequent_indent=" " * 10))
    print(f"class:    {cls.__module__}.{cls.__qualname__}\n")
    print("\n".join(_known_failure_lines(cls) + [""] + _parameter_lines(cls)))
    return 0


def _known_failure_lines(cls) -> list[str]:
    """Per known failure, the task, the parameter set it is declared for (its ``when``, if any),
    status and error range, then the reason."""
    from workbench.interface.method import declared_failures
    from workbench.interface.parameters import assignments

    declared = declared_failures(cls)
    if not declared:
        return ["known failures: none"]
    lines = ["known failures ('workbench check' holds a configuration to those that apply to its parameters):"]
    for task, failures in declared.items():
        for failure in failures:
            when = f" [{assignments(failure.when)}]" if failure.when else ""
            bounds = (
                f" (max error {failure.max_error[0]:.3g} to {failure.max_error[1]:.3g})" if failure.max_error else ""
            )
            lines += [f"  {task}{when}: {failure.status}{bounds}", _paragraph(failure.reason)]
    return lines


def _parameter_lines(cls) -> list[str]:
    """Per parameter, its name, type and default, then its description; under the docstring's
    headings if it has any."""
    from workbench.interface.parameters import parameters

    declared = parameters(cls.Params)
    if not declared:
        return ["parameters: none"]
    lines, group = [f"parameters (workbench solve TASK {cls.name} --set KEY=VALUE ...):"], ""
    for p in declared:
        if p.group != group:  # a heading of the docstring: "Recall:"
            group = p.group
            lines += ["", _paragraph(group, indent=0)]
        undocumented = f"(undocumented: no entry under 'Attributes:' in {cls.Params.__name__}'s docstring)"
        lines += [f"  {p.name} ({p.type}, default {p.default})", _paragraph(p.doc or undocumented)]
    return lines


def _width() -> int:
    """The width to wrap text to: the terminal's, at most 100 columns."""
    import shutil

    return min(shutil.get_terminal_size((100, 24)).columns, 100) - 1


def _paragraph(text: str, indent: int = 6) -> str:
    """``text`` as plain text, wrapped and indented."""
    import textwrap

    return textwrap.fill(_plain(text), _width(), initial_indent=" " * indent, subsequent_indent=" " * indent)


def _plain(text: str) -> str:
    """Docstring markup as plain text: ``code`` as code, :class:`~a.b.C` as C."""
    text = re.sub(r":\w+:`~?([\w.]+)`", lambda m: m.group(1).rsplit(".", 1)[-1], text)
    return text.replace("``", "")


def _parse_overrides(pairs: list[str]) -> dict[str, str]:
    overrides = {}
    for pair in pairs:
        key, sep, value = pair.partition("=")
        if not sep or not key:
            raise WorkbenchError(f"--set expects KEY=VALUE, got {pair!r}")
        key, value = key.strip(), value.strip()
        if key in overrides:
            raise WorkbenchError(f"--set {key} is given twice ({overrides[key]!r}, then {value!r}): give it once")
        overrides[key] = value
    return overrides


def _jsonable(value: Any) -> Any:
    """``value`` as strict JSON takes it: NaN and infinities as ``None`` (null), NumPy scalars and
    arrays as Python numbers and lists, inside dicts, lists and tuples too."""
    if isinstance(value, dict):
        return {str(key): _jsonable(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(item) for item in value]
    if isinstance(value, np.ndarray):
        return _jsonable(value.tolist())
    if isinstance(value, (np.floating, np.integer, np.bool_)):
        return _jsonable(value.item())
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


@contextmanager
def _solver_output_to_stderr() -> Iterator[None]:
    """Send whatever is printed to standard output inside the block to standard error, so that
    stdout holds the result alone (``--json`` parses): at the file-descriptor level, for a solver
    that prints from C (IPOPT writes to descriptor 1), and at Python's (``print``). C's buffers
    are flushed before descriptor 1 is restored, so nothing they held reaches stdout later."""
    if sys.stdout is None:  # stdout closed (workbench solve >&-): nothing to keep clean
        yield
        return
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        os.dup2(2, 1)
        with redirect_stdout(sys.stderr):
            yield
    finally:
        if sys.stderr is not None:
            sys.stderr.flush()
        _flush_c_streams()
        os.dup2(saved, 1)
        os.close(saved)


def _flush_c_streams() -> None:
    """``fflush(NULL)``: write out every C stdio buffer (where a C library's ``printf`` waits)."""
    import ctypes

    try:
        ctypes.CDLL(None).fflush(None)
    except (OSError, AttributeError):  # no C library to ask (not a POSIX system)
        pass


def cmd_solve(args: argparse.Namespace) -> int:
    """``workbench solve``: every argument checked (task, method and parameters, seed, record
    interval, plot path) before anything is computed; the solve's own output kept off stdout."""
    from workbench.interface.registry import make
    from workbench.model.standard_tasks import load_task
    from workbench.reports.plotting import plot_postures
    from workbench.running.runner import check_seed, run

    task = load_task(args.task)
    method = make(args.method, **_parse_overrides(args.overrides))
    check_seed(args.seed, "--seed")
    if args.record_every < 1:
        raise WorkbenchError(f"--record-every must be >= 1, got {args.record_every}")
    if args.plot:
        _check_plot_path(args.plot)
    if args.animate:
        from workbench.reports.animation import check_animation_path

        check_animation_path(args.animate, "--animate")
    with _solver_output_to_stderr():
        result = run(method, task, args.seed, record_every=args.record_every, drift=args.drift)
    row = result.row()
    if args.json:
        payload = dict(row)
        payload["params"] = result.params
        xs = result.solution.x if result.solution is not None and row["status"] != "failed" else []
        payload["x"] = [np.asarray(x).tolist() for x in xs]
        payload["y"] = [task.plant.fk(np.asarray(x)).tolist() for x in xs]
        payload["history"] = result.history.rows() if result.history is not None else []
        print(json.dumps(_jsonable(payload), allow_nan=False))
    else:
        width = max(len(key) for key in row)
        for key, value in row.items():
            print(f"{key:<{width}}  {value}")
    if args.plot:
        if row["status"] == "failed":
            print(f"workbench: no plot: the method failed ({row['message']})", file=sys.stderr)
        else:
            title = f"{task.name} / {method.name} (seed {args.seed})\n{row['status']}, max error {row['max_error']:.2g}"
            plot_postures(task, result.solution.x, args.plot, title)
    if args.animate:
        _animate_solution(task, method, result, args)
    return 0


def _animate_solution(task, method, result, args: argparse.Namespace) -> None:
    """``solve --animate FILE``: the solution's cycles (:func:`workbench.reports.animation.performances`)."""
    from workbench.reports.animation import Panel, animate, performances

    row = result.row()
    if row["status"] == "failed":
        print(f"workbench: no animation: the method failed ({row['message']})", file=sys.stderr)
        return
    with _solver_output_to_stderr():
        shown, note = performances(task, method, result.solution)
    verdict = "satisfied" if row["status"] == "satisfied" else "NOT satisfied"
    label = f"{method.name} (seed {args.seed}): {verdict}, max error {row['max_error']:.2g}"
    path = animate(task, [Panel(label, shown)], args.animate, f"{task.name}: {note}")
    print(f"wrote {path}", file=sys.stderr)


def cmd_animate(args: argparse.Namespace) -> int:
    """``workbench animate DIR``: one animation per task of a study folder (or the one asked)."""
    from pathlib import Path

    from workbench.reports.animation import animate_folder, check_animation_path
    from workbench.store.results_io import DATABASE

    folder = Path(args.folder)
    if not any((folder / name).exists() for name in (DATABASE, "results.csv")):
        raise WorkbenchError(f"{folder} has no {DATABASE} nor results.csv: run a grid study into it first")
    if args.out:
        check_animation_path(args.out, "--out")
    for path in animate_folder(folder, args.task, args.method, args.seed, args.out):
        print(f"wrote {path} ({path.stat().st_size / 1e6:.2f} MB)")
    return 0


def _check_plot_path(path: str) -> None:
    """``--plot FILE``: a :class:`WorkbenchError` unless a figure can be saved there
    (:func:`workbench.reports.plotting.figure_path_problem`)."""
    from workbench.reports.plotting import figure_path_problem

    problem = figure_path_problem(path)
    if problem:
        raise WorkbenchError(f"--plot {path}: {problem}")


@contextmanager
def _sigterm_as_ctrl_c() -> Iterator[None]:
    """While the block (a study's run) runs, SIGTERM (what ``timeout`` and batch schedulers
    send) raises :class:`~workbench.running.study_runner.Terminated` in the main thread, so that the
    run stops as on Ctrl-C: the rows stored and exported, the workers ended, one line, then exit
    status 143 (128 + 15; :func:`main`). A second SIGTERM while it stops is ignored, so that it
    does not cut the stop short. Outside the main thread (where no handler can be set) nothing
    changes."""
    import signal
    import threading

    from workbench.running.study_runner import Terminated

    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def stop(number: int, frame: object) -> None:
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        raise Terminated

    previous = signal.signal(signal.SIGTERM, stop)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def cmd_run(args: argparse.Namespace) -> int:
    import time

    from workbench.reports.summary import write_reports
    from workbench.running.catalogue import load_study
    from workbench.running.study import Study
    from workbench.running.study_runner import run_study

    study = load_study(args.study)
    folder = args.out or f"results/{study.name}"
    start = time.perf_counter()
    if not isinstance(study, Study):
        return _run_paper(study, folder, args, start)
    if args.quick:
        raise WorkbenchError(f"--quick applies to paper studies; {study.name!r} is a grid study")
    with _sigterm_as_ctrl_c():
        done = run_study(
            study,
            folder,
            seeds=args.seeds,
            methods=args.methods,
            tasks=args.tasks,
            workers=args.workers,
            dask=args.dask,
            fresh=args.fresh,
            quiet=args.quiet,
            time_limit=args.time_limit,
            record_every=args.record_every,
            wait=args.wait,
            recompute_changed=args.recompute_changed,
            reports=lambda folder: write_reports(folder, study.figures, args.workers, args.quiet),
        )
    print(
        f"{study.name}: {done.total} rows in {done.folder} ({done.computed} computed, {done.skipped} "
        f"already there, {done.failed} failed) in {time.perf_counter() - start:.1f} s; "
        f"see {done.folder / 'summary.md'} and {done.folder / 'figures'}"
    )
    if args.animate:
        from workbench.reports.animation import animate_folder

        written = animate_folder(done.folder, task_files=args.tasks or ())
        print(f"{len(written)} animations in {done.folder / 'animations'}")
    return 0


def _run_paper(study, folder: str, args: argparse.Namespace, start: float) -> int:
    """``workbench run`` for a paper study or the ``paper`` suite."""
    import time

    from workbench.paper.reproduction import PaperSuite, run_suite, verdict_word
    from workbench.running.catalogue import load_study

    for option in ("methods", "tasks", "dask", "time_limit", "record_every", "wait", "animate", "recompute_changed"):
        if getattr(args, option) not in (None, False):
            raise WorkbenchError(f"--{option.replace('_', '-')} does not apply to paper study {study.name!r}")
    if args.seeds is not None and not 1 <= args.seeds <= MAX_PAPER_SEEDS:
        raise WorkbenchError(
            f"--seeds must be from 1 to {MAX_PAPER_SEEDS} for paper study {study.name!r}, got {args.seeds}"
        )
    with _sigterm_as_ctrl_c():
        if isinstance(study, PaperSuite):
            records = run_suite(
                [load_study(n) for n in study.studies],
                folder,
                args.seeds,
                args.quick,
                args.fresh,
                args.quiet,
                workers=args.workers,
            )
            summary = f"{folder}/summary.md"
        else:
            records = run_suite([study], folder, args.seeds, args.quick, args.fresh, args.quiet)
            summary = f"{folder}/{study.name}/summary.md"
    for record in records:
        word = verdict_word(record)
        print(f"{record['study']:<20} {word.upper() if record['status'] == 'failed' else word:<14} {record['verdict']}")
    print(
        f"{study.name}: {len(records)} {'study' if len(records) == 1 else 'studies'} in {folder} "
        f"in {time.perf_counter() - start:.1f} s; see {summary}"
    )
    return 1 if any(r["status"] == "failed" for r in records) else 0


def cmd_check(args: argparse.Namespace) -> int:
    """The conformance checks (:mod:`workbench.testing`) of a configuration (the method with the
    parameters of ``--set``, parsed as ``workbench solve`` parses them) as a table, its last line
    naming the configuration; status 1 if any check fails."""
    from workbench.testing import check_method, configuration

    config = configuration(args.method, _parse_overrides(args.overrides))
    results = check_method(config, args.tasks)
    checks = list(dict.fromkeys(r.check.removeprefix("check_") for r in results))
    tasks = list(dict.fromkeys(r.task for r in results))
    named = _task_names(tasks)
    verdict = {(r.check.removeprefix("check_"), r.task): r for r in results}
    width = max(len(t) for t in [*named.values(), "task"])
    print(f"{'task':<{width}}  " + "  ".join(checks))
    for task in tasks:
        cells = ["pass" if verdict[c, task].passed else "FAIL" for c in checks]
        print((f"{named[task]:<{width}}  " + "  ".join(f"{cell:<{len(c)}}" for cell, c in zip(cells, checks))).rstrip())
    failures = [r for r in results if not r.passed]
    for r in failures:
        print(f"FAIL {r.check}[{named[r.task]}]: {r.detail}")
    print(f"{config.label}: {len(results) - len(failures)} passed, {len(failures)} failed")
    return 1 if failures else 0


def _task_names(tasks: list[str]) -> dict[str, str]:
    """Per task as given (a name or a task file), the name ``check`` shows: the task's own name, or
    for a file whose task shares its name with another of ``tasks``, the file as given."""
    from collections import Counter

    from workbench.model.standard_tasks import load_task

    own = {task: load_task(task).name for task in tasks}
    shared = Counter(own.values())
    return {task: name if shared[name] == 1 else task for task, name in own.items()}


def cmd_rebuild(args: argparse.Namespace) -> int:
    """``workbench report DIR`` / ``workbench plot DIR``: a study folder's summaries or figures,
    rebuilt from its files alone (a grid study's store, or its CSV exports; a paper study's or
    suite's finding.json and figure_data.npz)."""
    from pathlib import Path

    from workbench.paper.reproduction import paper_folders
    from workbench.store.results_io import DATABASE

    folder = Path(args.folder)
    if not folder.is_dir():
        raise WorkbenchError(f"{folder} does not exist or is not a folder")
    if paper_folders(folder):
        return _rebuild_paper(folder, args.command)
    if not any((folder / name).exists() for name in (DATABASE, "results.csv")):
        raise WorkbenchError(
            f"{folder} has no {DATABASE} nor results.csv (a grid study) nor finding.json (a paper "
            f"study, in it or its subfolders): run a study into it first"
        )
    from workbench.store.results_io import read_table

    if read_table(folder, "results.csv").empty:
        raise WorkbenchError(f"{folder} has no complete rows (see any warning above): 'workbench run' computes them")
    if args.command == "report":
        from workbench.reports.summary import write_summary
        from workbench.store.results_io import export_folder

        print(f"wrote {write_summary(folder)}")
        if export_folder(folder):
            print(f"wrote the CSV exports of {folder / DATABASE}")
    else:
        from workbench.reports.figures import draw_figures

        print(f"{len(draw_figures(folder, workers=os.cpu_count() or 1))} figure files in {folder / 'figures'}")
    return 0


def _rebuild_paper(folder, command: str) -> int:
    """``report``: every summary.md of a paper folder, one line per file; ``plot``: each study's
    figures, one line per study."""
    from workbench.paper.reproduction import redraw_paper_figures, write_paper_summaries

    if command == "report":
        for path in write_paper_summaries(folder):
            print(f"wrote {path}")
        return 0
    for name, study, paths in redraw_paper_figures(folder):
        if paths is None:
            print(
                f"{name}: no figure data this version can draw (a failed run, or another version's); "
                f"redraw by running it again: workbench run {name} --fresh --out {study.parent}"
            )
        else:
            print(f"{name}: {len(paths)} figure files in {study / 'figures'}")
    return 0


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit status."""
    import robots

    args = build_parser().parse_args(argv)
    try:
        from workbench.interface.registry import load_plugin

        for plugin in args.load + getattr(args, "load_after", []):
            load_plugin(plugin)
        commands = {
            "list": lambda _: cmd_list(),
            "robots": lambda _: cmd_robots(),
            "run": cmd_run,
            "plot": cmd_rebuild,
            "report": cmd_rebuild,
            "check": cmd_check,
            "solve": cmd_solve,
            "describe": cmd_describe,
            "animate": cmd_animate,
        }
        status = commands[args.command](args)
        if sys.stdout is not None:  # None when stdout was closed (workbench list >&-)
            sys.stdout.flush()  # a closed pipe shows here, inside the handler below, not at exit
        return status
    except (WorkbenchError, robots.RobotError) as error:
        print(f"workbench: error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as interrupt:  # Ctrl-C or SIGTERM: one line, and the workers are already ended
        import signal

        print(f"workbench: {interrupt.args[0] if interrupt.args else 'interrupted'}", file=sys.stderr)
        return 128 + getattr(interrupt, "signal", signal.SIGINT)  # 130, or 143 (Terminated)
    except BrokenPipeError:  # the reader closed the pipe (workbench list | head): end quietly
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # no second error at exit
        return 0
    except OSError as error:
        if error.errno not in WRITE_ERRNOS:
            raise
        print(f"workbench: error: {_write_error(error)}", file=sys.stderr)
        return 2


def _write_error(error: OSError) -> str:
    """A full disk, a read-only file system or a refused permission, in one line naming the file:
    ``cannot write results/x/summary.md: No space left on device``."""
    problem = error.strerror or os.strerror(error.errno)
    names = [str(name) for name in (error.filename, error.filename2) if name is not None]
    where = " -> ".join(names) if names else "a file"
    if error.errno in (errno.EACCES, errno.EPERM):
        return f"{where}: {problem} (no permission to write or read it)"
    return f"cannot write {where}: {problem}"
