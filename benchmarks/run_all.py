"""Every benchmark in one run, written to ``benchmarks/RESULTS.md``.

    python benchmarks/run_all.py [--old CHECKOUT] [--quick] [--no-studies] [--no-tests] [--out FILE]

Sections (each figure beside a reference measured in the same run, since the machine is shared;
with ``--old``, a checkout of an earlier commit, the figures of issue #20 are measured on it too,
in fresh processes alternating with this one, so the two see the same load):

1. Peers at equal precision: the same random reachable targets of Manipulator I (seeded), each a
   one-step task solved from the centre posture by ``pseudoinverse``, ``pink`` and ``rtb-lm``
   through the method interface and by the raw ``ik_LM`` call, each in the configuration stated;
   time per solve, success (error <= 1e-6 within the bounds). Then the workbench's own cost per
   row on those tasks: ``run`` (setup, solve, judging, the result), ``judge`` alone, ``row()``.
2. The learner: learning trials of ``cyclic-square`` per network, one network and 64 / 1000
   batched (Torch with one intra-op thread, and with its default).
3. Growth: time against the number of steps (trajopt's build, wall and CPU, and solve, and
   pseudoinverse: circles of 4..4096 buttons, reusing ``benchmarks/trajopt.py``; the learner:
   4..64) and against the number of seeds, with the least-squares exponent in log-log.
4. The studies: ``workbench run compare`` on a new Numba cache (a machine's first run) and again
   (its second), its rows checked against the old checkout's (every column but the timings),
   and ``workbench run paper``.
5. The test suite (the README's ``python -m pytest``), quiet and beside two CPU-bound processes.
6. Profiles (pyinstrument) of each method's slowest path: the top frames.
7. Issue #20's targets against the figures of this run, beside the old checkout's.

Not part of the test suite (pytest collects ``tests/`` only).
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CHECKOUT = Path(os.environ.get("EDOF_CHECKOUT", ROOT))
"""The checkout measured: this one, or in a ``--worker`` process the one it was given."""
sys.path[:0] = [str(CHECKOUT), str(CHECKOUT / "benchmarks")]

import numpy as np  # noqa: E402
import torch  # noqa: E402
import trajopt as trajopt_bench  # noqa: E402  (benchmarks/trajopt.py)
from sequential_network import seconds_per_trial  # noqa: E402  (benchmarks/sequential_network.py)

from methods.sequential_network import SequentialNetwork  # noqa: E402
from workbench import available, load_task, make  # noqa: E402
from workbench.model.constraints import TargetConstraint  # noqa: E402
from workbench.model.task import Sequence, Task  # noqa: E402

SUCCESS = 1e-6
"""A peer solve succeeds when its error is at most this, workspace units, within the bounds."""


def one_step(robot, target: np.ndarray) -> Task:
    """A task of one step: reach ``target``."""
    return Task("target", robot, (Sequence("s", (TargetConstraint.build(target),)),))


def fit(sizes, seconds) -> float:
    """Least-squares exponent of ``seconds ~ sizes^k`` in log-log."""
    return float(np.polyfit(np.log(sizes), np.log(seconds), 1)[0])


def best_of(fn: Callable[[], object], repeats: int) -> float:
    """Shortest of ``repeats`` wall times of ``fn()``, seconds (the least disturbed run)."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


# ------------------------------------------------------------------------------------- peers


def peers_section(n_targets: int, out: list[str], figures: dict[str, float]) -> None:
    robot = load_task("cyclic-square").plant
    rng = np.random.default_rng(0)
    targets = robot.fk(rng.uniform(robot.lower, robot.upper, (n_targets, robot.dof)))
    tasks = [one_step(robot, t) for t in targets]
    rows = []
    names = ["pseudoinverse"] + [n for n in ("pink", "rtb-lm") if n in available()]
    for name in names:
        method = make(name)
        method.solve(tasks[0], 0)  # imports and caches outside the timing
        start = time.perf_counter()
        xs = [method.solve(task, 0).x for task in tasks]
        wall = (time.perf_counter() - start) / n_targets
        x = np.array([x[0][0] if x else np.full(robot.dof, np.nan) for x in xs])
        error = np.linalg.norm(robot.fk(np.nan_to_num(x)) - targets, axis=1)
        outside = ~np.all(np.abs(x) <= 1.0, axis=1)
        rows.append((name, wall, np.mean((error <= SUCCESS) & ~outside), np.mean(outside)))
    if "rtb-lm" in available():
        from methods.peers.rtb_ik import chains

        chain = chains(robot)[0]
        mask = np.array([1.0, 1, 0, 0, 0, 0])
        goals = [np.eye(4) for _ in targets]
        for goal, t in zip(goals, targets):
            goal[:2, 3] = t
        start = time.perf_counter()
        found = [chain.ets.ik_LM(g, q0=np.zeros(6), tol=0.5e-18, mask=mask) for g in goals]
        wall = (time.perf_counter() - start) / n_targets
        q = np.array([f.q for f in found])
        lo, hi = robot.model.lowerPositionLimit, robot.model.upperPositionLimit
        outside = ~np.all((q >= lo - 1e-12) & (q <= hi + 1e-12), axis=1)
        tips = np.array([chain.ets.fkine(qq).t[:2] for qq in q])
        ok = (np.linalg.norm(tips - targets, axis=1) <= SUCCESS) & ~outside
        rows.append(("ik_LM alone (raw call, its own restarts)", wall, ok.mean(), outside.mean()))
    harness = side_figures("harness")
    reference = rows[0][1]
    walls = {name: wall for name, wall, _, _ in rows}
    figures.update(
        pseudoinverse=reference,
        pseudoinverse_outside=rows[0][3],
        pink=walls.get("pink", np.nan),
        ik_lm=walls.get("ik_LM alone (raw call, its own restarts)", np.nan),
    )
    out += [
        f"## 1. Peers: {n_targets} random reachable targets of Manipulator I (seed 0), each from the centre posture\n",
        "| solver | time per solve (us) | ratio to pseudoinverse | success | outside bounds |",
        "|---|---:|---:|---:|---:|",
    ]
    for name, wall, ok, outside in rows:
        out.append(f"| {name} | {1e6 * wall:.1f} | {wall / reference:.3f} | {ok:.3f} | {outside:.3f} |")
    out += [
        "",
        "Configurations, each at the same final precision (error <= 1e-6, the workbench's "
        "tolerance; the raw call reaches 1e-9) and the same joint bounds: `pseudoinverse` with its "
        "defaults (compiled Newton loop, tolerance 1e-9 on the step error, damping 0, line search "
        "within the bounds); `pink` with its configuration limits and DAQP, the method's defaults; "
        "`rtb-lm` through the method (one `ik_LM` search per call, restarts drawn from the seed, "
        "`joint_limits=True`); the raw `ETS.ik_LM` with `tol=0.5e-18`, `q0` the centre posture, the "
        "planar mask `[1, 1, 0, 0, 0, 0]`, its own restarts and `joint_limits` default (True). "
        "Times are per target, the least of the calls' total over the targets.",
        "",
        f"The workbench's own cost per row on these one-step tasks (median of {harness['targets']} "
        "targets, the least of 3 passes):",
        "",
        "| part | us per row | ratio to the pseudoinverse's solve |",
        "|---|---:|---:|",
    ]
    for part in ("solve", "run", "judge", "row"):
        out.append(f"| `{part}` | {harness[part]:.1f} | {harness[part] / harness['solve']:.2f} |")
    out.append("")
    figures.update(harness_run=harness["run"], harness_solve=harness["solve"])


# ------------------------------------------------------------------------------------ learner


def learner_trial_time(batch: int, trials: int, task_name: str = "cyclic-square") -> float:
    """Seconds per learning trial for ``batch`` networks (``trials`` trials, no early stop)."""
    return seconds_per_trial(load_task(task_name), batch, trials)[0]


def learner_section(quick: bool, out: list[str], figures: dict[str, float]) -> None:
    trials = 100 if quick else 200
    default_threads = torch.get_num_threads()
    out += [
        "## 2. sequential-network: learning trials of cyclic-square\n",
        "| intra-op threads | networks | us per trial | us per trial per network | ratio to one network |",
        "|---:|---:|---:|---:|---:|",
    ]
    for threads in sorted({1, default_threads}):
        torch.set_num_threads(threads)
        single = learner_trial_time(1, trials)
        for batch in (1, 64, 1000):
            t = single if batch == 1 else learner_trial_time(batch, trials if batch < 1000 else trials // 4)
            out.append(f"| {threads} | {batch} | {1e6 * t:.0f} | {1e6 * t / batch:.2f} | {t / batch / single:.4f} |")
            figures[f"learner_{threads}_{batch}"] = t / batch
    torch.set_num_threads(default_threads)
    out.append("")


# ------------------------------------------------------------------------------------- growth


def circle_steps(n: int) -> Task:
    return trajopt_bench.circle_task(n)


def growth_section(quick: bool, out: list[str], figures: dict[str, float]) -> None:
    sizes = [4, 16, 64, 256, 1024] if quick else [4, 16, 64, 256, 1024, 4096]
    rows = {"trajopt (build + solve)": [], "pseudoinverse": []}
    for n in sizes:
        task = circle_steps(n)
        rows["trajopt (build + solve)"].append(best_of(lambda: make("trajopt").solve(task, 0), 1))
        rows["pseudoinverse"].append(best_of(lambda: make("pseudoinverse").solve(task, 0), 1 if n > 256 else 3))
    mu_strategy = make("trajopt").params.mu_strategy
    ipopt = [trajopt_bench.ipopt_solve(circle_steps(n), 1, mu_strategy)["solve"] for n in sizes]
    rows["trajopt: one IPOPT solve after the build"] = ipopt
    figures["trajopt_256"] = ipopt[sizes.index(256)]
    learn_sizes = [4, 8, 16, 32, 64]
    default_threads = torch.get_num_threads()
    torch.set_num_threads(1)
    learn = []
    for n in learn_sizes:
        task = circle_steps(n)
        learn.append(seconds_per_trial(task, 1, 50)[0])
    torch.set_num_threads(default_threads)
    out += [
        "## 3. Growth with the number of steps (a circle of n buttons, Manipulator I)\n",
        "| method | " + " | ".join(f"n={n}" for n in sizes) + " | exponent (n >= 64) | ratio n=max / n=4 |",
        "|---|" + "---:|" * (len(sizes) + 2),
    ]
    for name, seconds in rows.items():
        big = [i for i, n in enumerate(sizes) if n >= 64]
        k = fit(np.array(sizes)[big], np.array(seconds)[big])
        out.append(
            f"| {name} (s) | "
            + " | ".join(f"{s:.4g}" for s in seconds)
            + f" | {k:.2f} | {seconds[-1] / seconds[0]:.0f} |"
        )
    out += [
        "",
        "| method | " + " | ".join(f"n={n}" for n in learn_sizes) + " | exponent | ratio n=64 / n=4 |",
        "|---|" + "---:|" * (len(learn_sizes) + 2),
        "| sequential-network, s per trial (1 thread) | "
        + " | ".join(f"{s:.4g}" for s in learn)
        + f" | {fit(np.array(learn_sizes), np.array(learn)):.2f} | {learn[-1] / learn[0]:.1f} |",
        "",
    ]
    seeds = [1, 2, 4, 8] if quick else [1, 2, 4, 8, 16]
    task = load_task("cyclic-square")
    per_seed = {"pseudoinverse": [], "trajopt": [], "sequential-network (solve_many)": []}
    for s in seeds:
        per_seed["pseudoinverse"].append(best_of(lambda: [make("pseudoinverse").solve(task, k) for k in range(s)], 1))
        per_seed["trajopt"].append(best_of(lambda: [make("trajopt").solve(task, k) for k in range(s)], 1))
        per_seed["sequential-network (solve_many)"].append(
            best_of(lambda: SequentialNetwork().solve_many(task, list(range(s))), 1)
        )
    out += [
        "## Growth with the number of seeds (cyclic-square)\n",
        "| method | " + " | ".join(f"{s} seeds" for s in seeds) + " | exponent |",
        "|---|" + "---:|" * (len(seeds) + 1),
    ]
    for name, seconds in per_seed.items():
        out.append(
            f"| {name} (s) | "
            + " | ".join(f"{v:.3g}" for v in seconds)
            + f" | {fit(np.array(seeds), np.array(seconds)):.2f} |"
        )
    out.append("")


# ---------------------------------------------------------------------- measured in a checkout


def side_figures(what: str, checkout: Path = ROOT) -> dict:
    """The figures of ``what`` (:func:`worker`) measured in a fresh process on ``checkout``."""
    env = dict(os.environ, EDOF_CHECKOUT=str(checkout), PYTHONPATH=str(checkout))
    done = subprocess.run(
        [sys.executable, __file__, "--worker", what], env=env, cwd=tempfile.gettempdir(), capture_output=True, text=True
    )
    if done.returncode:
        raise RuntimeError(f"{what} on {checkout} failed: {done.stderr.strip().splitlines()[-1:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def worker(what: str) -> dict:
    """Measure ``what`` on :data:`CHECKOUT` (its modules are the ones imported): ``harness`` (the
    pseudoinverse's solve and the workbench's cost per row on one-step tasks, us), ``learner:B``
    (us per trial per network of B networks, one thread), ``build:N`` (trajopt's NLP build at N
    steps, wall and CPU seconds)."""
    kind, _, arg = what.partition(":")
    if kind == "harness":
        from workbench.measure.metrics import judge
        from workbench.running.runner import run

        robot = load_task("cyclic-square").plant
        targets = robot.fk(np.random.default_rng(0).uniform(robot.lower, robot.upper, (300, robot.dof)))
        tasks = [one_step(robot, t) for t in targets]
        method = make("pseudoinverse")
        method.setup(tasks[0])
        run(method, tasks[0], 0)
        solutions = [method.solve(task, 0) for task in tasks]
        results = [run(method, task, 0) for task in tasks]
        parts = {
            "solve": lambda: [method.solve(task, 0) for task in tasks],
            "run": lambda: [run(method, task, 0) for task in tasks],
            "judge": lambda: [judge(task, solution) for task, solution in zip(tasks, solutions)],
            "row": lambda: [result.row() for result in results],
        }
        return {name: 1e6 * best_of(fn, 3) / len(tasks) for name, fn in parts.items()} | {"targets": len(tasks)}
    if kind == "learner":
        torch.set_num_threads(1)
        batch = int(arg)
        return {"us": 1e6 * learner_trial_time(batch, 200 if batch < 1000 else 50) / batch}
    if kind == "build":
        from methods.trajopt import Problem, Trajopt

        task = circle_steps(int(arg))
        options = Trajopt()._options()
        Problem(circle_steps(4), "ipopt", options)  # CasADi's first build in a process pays its own loading
        walls, cpus = [], []
        for _ in range(1 if int(arg) > 1024 else 3):
            wall, cpu = time.perf_counter(), time.process_time()
            Problem(task, "ipopt", options)  # the build itself, not the cache of problem()
            walls.append(time.perf_counter() - wall)
            cpus.append(time.process_time() - cpu)
        return {"wall": statistics.median(walls), "cpu": statistics.median(cpus)}
    raise ValueError(what)


# ------------------------------------------------------------------------------------ studies


def timed_command(command: list[str], checkout: Path, env: dict[str, str] | None = None) -> tuple[float, str]:
    """Seconds of ``command`` run from a temporary folder with ``checkout`` on the path, and its
    last line of output."""
    environment = dict(os.environ, PYTHONPATH=str(checkout), **(env or {}))
    start = time.perf_counter()
    done = subprocess.run(command, cwd=tempfile.gettempdir(), env=environment, capture_output=True, text=True)
    wall = time.perf_counter() - start
    last = (done.stdout.strip().splitlines() or done.stderr.strip().splitlines() or [""])[-1]
    return (wall if done.returncode == 0 else float("nan")), f"exit status {done.returncode}: {last}"


PEERS = {"pink", "rtb-lm"}
"""The methods the ``peers`` extra registers, left out of the timed ``compare`` (the README's main
job, on an install without extras)."""


def compare_run(checkout: Path, out: Path, cache: Path | None) -> tuple[float, str]:
    """``workbench run compare --fresh`` on ``checkout`` into ``out``, with the methods of an
    install without extras; with ``cache``, Numba's cache there (an empty folder: a new
    machine)."""
    command = [sys.executable, "-m", "workbench", "run", "compare", "--fresh", "--quiet", "--out", str(out)]
    command += ["--methods", ",".join(sorted(set(available()) - PEERS))]  # the README's install: no extras
    return timed_command(command, checkout, {"NUMBA_CACHE_DIR": str(cache)} if cache else None)


def rows_differing(new: Path, old: Path) -> str:
    """Per method, how many rows of ``new``'s results.csv differ from ``old``'s in any column but
    the timings (``workbench.store.columns.TIME_COLUMNS``, the row counts of the other tables and the
    checksum)."""
    import pandas as pd

    from workbench.store.columns import TIME_COLUMNS

    key = ["task", "method", "param_hash", "seed"]
    a = pd.read_csv(new / "results.csv", dtype=str, keep_default_na=False).sort_values(key).reset_index(drop=True)
    b = pd.read_csv(old / "results.csv", dtype=str, keep_default_na=False).sort_values(key).reset_index(drop=True)
    if len(a) != len(b) or not (a[key].values == b[key].values).all():
        return f"the grids differ ({len(a)} rows against {len(b)})"
    ignored = set(TIME_COLUMNS) | {"history_rows", "trajectory_rows", "crc32"}
    columns = [c for c in a.columns if c not in ignored and c in b.columns]
    differ = (a[columns].values != b[columns].values).any(axis=1)
    counts = a[differ].groupby("method").size()
    if not differ.any():
        return f"all {len(a)} rows equal (every column but the timings)"
    notes = []
    for method, count in counts.items():
        rows = differ & (a["method"] == method).to_numpy()
        changed = [c for c in columns if (a.loc[rows, c] != b.loc[rows, c]).any()]
        notes.append(f"{method}: {count} of {int((a['method'] == method).sum())} rows differ ({', '.join(changed)})")
    return "; ".join(notes)


def studies_section(old: Path | None, out: list[str], figures: dict[str, float]) -> None:
    work = Path(tempfile.mkdtemp(prefix="bench-studies-"))
    first, first_line = compare_run(ROOT, work / "compare-first", work / "numba-cache")
    second, second_line = compare_run(ROOT, work / "compare", work / "numba-cache")  # the cache the first wrote
    paper, paper_line = timed_command(
        [sys.executable, "-m", "workbench", "run", "paper", "--fresh", "--quiet", "--out", str(work / "paper")], ROOT
    )
    figures.update(compare=second, compare_first=first, paper=paper)
    out += [
        "## 4. The studies\n",
        "| run | s | ratio | what it said |",
        "|---|---:|---:|---|",
        f"| `workbench run compare`, a new Numba cache (a machine's first run) | {first:.1f} | {first / second:.2f} "
        f"| {first_line} |",
        f"| `workbench run compare`, again (the second run) | {second:.1f} | 1.00 | {second_line} |",
        f"| `workbench run paper` | {paper:.1f} | | {paper_line} |",
    ]
    if old is not None:
        old_compare, old_line = compare_run(old, work / "compare-old", None)
        old_paper, old_paper_line = timed_command(
            [sys.executable, "-m", "workbench", "run", "paper", "--fresh", "--quiet", "--out", str(work / "paper-old")],
            old,
        )
        figures.update(old_compare=old_compare, old_paper=old_paper)
        out += [
            f"| old checkout: `workbench run compare` (second run) | {old_compare:.1f} | {old_compare / second:.2f} "
            f"| {old_line} |",
            f"| old checkout: `workbench run paper` | {old_paper:.1f} | {old_paper / paper:.2f} | {old_paper_line} |",
            "",
            "Rows of this checkout's compare against the old one's: "
            f"{rows_differing(work / 'compare', work / 'compare-old')}.",
        ]
    out.append("")
    shutil.rmtree(work, ignore_errors=True)


def tests_section(out: list[str], figures: dict[str, float]) -> None:
    """The README's test command, quiet and beside two CPU-bound processes."""
    command = [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider"]

    def suite() -> tuple[float, str]:
        start = time.perf_counter()
        done = subprocess.run(command, cwd=ROOT, capture_output=True, text=True)
        last = (done.stdout.strip().splitlines() or [""])[-1]
        return time.perf_counter() - start, f"exit status {done.returncode}: {last}"

    quiet, quiet_line = suite()
    burners = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(2)]
    try:
        loaded, loaded_line = suite()
    finally:
        for burner in burners:
            burner.kill()
    figures.update(tests=quiet, tests_loaded=loaded)
    out += [
        "## 5. The test suite (`python -m pytest`)\n",
        "| machine | s | what it said |",
        "|---|---:|---|",
        f"| quiet | {quiet:.0f} | {quiet_line} |",
        f"| two CPU-bound processes beside it | {loaded:.0f} | {loaded_line} |",
        "",
    ]


# ----------------------------------------------------------------------------------- profiles


def profiles_section(out: list[str]) -> None:
    try:
        from pyinstrument import Profiler
    except ImportError:
        out += ["## 6. Profiles\n", "pyinstrument is not installed (`pip install -e '.[bench]'`).", ""]
        return
    task = load_task("cyclic-square")
    paths = {
        "pseudoinverse, per-step solve (circle of 256)": lambda: make("pseudoinverse").solve(circle_steps(256), 0),
        "trajopt, circle of 1024 (build + solve)": lambda: make("trajopt").solve(circle_steps(1024), 0),
        "sequential-network, cyclic-square, one network": lambda: SequentialNetwork().solve(task, 0),
    }
    out.append("## 6. Profiles (pyinstrument, top of the call tree)\n")
    for label, fn in paths.items():
        profiler = Profiler(interval=0.001)
        profiler.start()
        fn()
        profiler.stop()
        text = profiler.output_text(unicode=False, color=False, show_all=False)
        lines = [line for line in text.splitlines() if line.strip() and "|" in line or line.startswith("`-")]
        out += [f"### {label}\n", "```", *lines[:28], "```", ""]


# ------------------------------------------------------------------------------------ targets


def targets_section(old: Path | None, out: list[str], figures: dict[str, float]) -> None:
    """Issue #20's targets against this run's figures, beside the old checkout's where ``--old``
    was given (a figure not measured in this run says so)."""
    f = figures.get
    before = {}
    if old is not None:
        harness = side_figures("harness", old)
        before = {
            "learner": side_figures("learner:1000", old)["us"],
            "build_256": side_figures("build:256", old)["wall"],
            "build_4096": side_figures("build:4096", old)["wall"],
            "harness": harness["run"] - harness["solve"],
            "pinv": harness["solve"],
            "compare": f("old_compare", np.nan),
            "paper": f("old_paper", np.nan),
        }
    now = {
        "learner": side_figures("learner:1000")["us"],
        "build_256": side_figures("build:256")["wall"],
        "build_4096": side_figures("build:4096")["wall"],
    }
    rows = [
        ("`workbench run compare` (second run) <= 60 s", f("compare", np.nan), before.get("compare"), 60.0, "s"),
        ("first compare run <= 1.3 x the second", f("compare_first", np.nan) / f("compare", np.nan), None, 1.3, "x"),
        ("test suite <= 90 s, quiet", f("tests", np.nan), None, 90.0, "s"),
        ("test suite <= 240 s beside two CPU-bound processes", f("tests_loaded", np.nan), None, 240.0, "s"),
        ("trajopt build at n = 256 <= 0.15 s", now["build_256"], before.get("build_256"), 0.15, "s"),
        ("trajopt build at n = 4096 <= 2.5 s", now["build_4096"], before.get("build_4096"), 2.5, "s"),
        (
            "learner, 1000 batched, <= 5 us per network per trial (1 thread)",
            now["learner"],
            before.get("learner"),
            5.0,
            "us",
        ),
        ("`workbench run paper` <= 45 s", f("paper", np.nan), before.get("paper"), 45.0, "s"),
        ("pseudoinverse per target <= 2 x raw ik_LM", f("pseudoinverse", np.nan) / f("ik_lm", np.nan), None, 2.0, "x"),
        (
            "the workbench's cost per row (run minus solve) <= the pseudoinverse's solve",
            (f("harness_run", np.nan) - f("harness_solve", np.nan)) / f("harness_solve", np.nan),
            None if not before else before["harness"] / before["pinv"],
            1.0,
            "x",
        ),
    ]
    out += [
        "## 7. Targets of issue #20, from the figures of this run\n",
        "| target | old checkout | measured | met |",
        "|---|---:|---:|---|",
    ]
    for name, value, previous, limit, unit in rows:
        met = "not measured" if not np.isfinite(value) else ("yes" if value <= limit else "no")
        was = "" if previous is None or not np.isfinite(previous) else f"{previous:.3g} {unit}"
        out.append(f"| {name} | {was} | {value:.3g} {unit} | {met} |")
    out += ["", "Where the time goes for the targets not met: `benchmarks/README.md`.", ""]


# ---------------------------------------------------------------------------------------- main


def stamp(old: Path | None) -> list[str]:
    import casadi
    import numba
    import pinocchio

    from workbench.store.provenance import environment

    machine = environment()  # the commit (marked when the tree has uncommitted changes) and the CPU
    versions = [
        f"python {platform.python_version()}",
        f"numpy {np.__version__}",
        f"torch {torch.__version__}",
        f"pinocchio {pinocchio.__version__}",
        f"casadi {casadi.__version__}",
        f"numba {numba.__version__}",
    ]
    for module in ("pink", "roboticstoolbox"):
        try:
            versions.append(f"{module} {__import__(module).__version__}")
        except ImportError:
            versions.append(f"{module} not installed")
    load = " ".join(open("/proc/loadavg").read().split()[:3]) if Path("/proc/loadavg").exists() else "?"
    beside = ""
    if old is not None:
        commit = subprocess.run(["git", "-C", str(old), "rev-parse", "--short", "HEAD"], capture_output=True, text=True)
        beside = f", beside the old checkout at commit {commit.stdout.strip() or old}"
    return [
        f"Measured {datetime.datetime.now().isoformat(timespec='minutes')} at commit {machine['commit']}{beside}, "
        f"on {machine['cpu']} "
        f"(load average before the run: {load}; the machine is shared, so compare ratios, not seconds).",
        "",
        "Versions: " + ", ".join(versions) + ".",
        "",
    ]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--old", type=Path, help="a checkout of an earlier commit, measured beside this one")
    parser.add_argument("--quick", action="store_true", help="smaller sizes (a smoke run)")
    parser.add_argument("--no-studies", action="store_true", help="skip timing the compare and paper studies")
    parser.add_argument("--no-tests", action="store_true", help="skip timing the test suite")
    parser.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "RESULTS.md")
    parser.add_argument("--worker", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        print(json.dumps(worker(args.worker)))
        return
    import warnings

    warnings.filterwarnings("ignore")
    out = ["# Benchmark results", "", "Written by `python benchmarks/run_all.py`.", ""] + stamp(args.old)
    figures: dict[str, float] = {}
    sections = [
        lambda: peers_section(200 if args.quick else 1000, out, figures),
        lambda: learner_section(args.quick, out, figures),
        lambda: growth_section(args.quick, out, figures),
    ]
    if not args.no_studies:
        sections.append(lambda: studies_section(args.old, out, figures))
    if not args.no_tests:
        sections.append(lambda: tests_section(out, figures))
    sections += [lambda: profiles_section(out), lambda: targets_section(args.old, out, figures)]
    for section in sections:
        section()
        print("\n".join(out[-3:]), flush=True)
    args.out.write_text("\n".join(out) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
