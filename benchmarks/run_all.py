"""Every benchmark in one run, written to ``benchmarks/RESULTS.md``.

    python benchmarks/run_all.py [--quick] [--no-compare] [--out benchmarks/RESULTS.md]

Sections (each figure beside a reference measured in the same run, since the machine is shared):

1. Peers: the same 1000 random reachable targets of Manipulator I (seeded), each a one-step task
   solved from the centre posture by ``pseudoinverse``, ``pink`` (with its configuration limits)
   and ``rtb-lm`` (``ik_LM``) through the method interface, and by the raw ``ik_LM`` call; time
   per solve, success (error <= 1e-6), share of postures outside the joint bounds.
2. The learner: learning trials of ``cyclic-square`` per network, one network and 64 / 1000
   batched (Torch with one intra-op thread, and with its default).
3. Growth: time against the number of steps (trajopt and pseudoinverse: circles of 4..4096
   buttons, reusing ``benchmarks/trajopt.py``; the learner: 4..64) and against the number of
   seeds, with the least-squares exponent in log-log.
4. The ``compare`` study's wall time (``python -m workbench run compare --fresh --quiet``).
5. Profiles (pyinstrument) of each method's slowest path: the top frames.
6. Issue #8's targets against the figures of this run, met or not.

Not part of the test suite (pytest collects ``tests/`` only).
"""

from __future__ import annotations

import argparse
import datetime
import platform
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "benchmarks")]

import numpy as np  # noqa: E402
import torch  # noqa: E402
import trajopt as trajopt_bench  # noqa: E402  (benchmarks/trajopt.py)
from sequential_network import seconds_per_trial  # noqa: E402  (benchmarks/sequential_network.py)

from methods.sequential_network import SequentialNetwork  # noqa: E402
from workbench import available, load_task, make  # noqa: E402
from workbench.constraints import TargetConstraint  # noqa: E402
from workbench.task import Sequence, Task  # noqa: E402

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
    out.append("")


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


# ------------------------------------------------------------------------------------ compare


def compare_section(out: list[str], figures: dict[str, float]) -> None:
    command = [sys.executable, "-m", "workbench", "run", "compare", "--fresh", "--quiet", "--out", "/tmp/bench-compare"]
    start = time.perf_counter()
    done = subprocess.run(command, cwd=ROOT, capture_output=True, text=True)
    wall = time.perf_counter() - start
    figures["compare"] = wall if done.returncode == 0 else np.nan
    last = (done.stdout.strip().splitlines() or [done.stderr.strip()])[-1]
    out += [
        "## 4. The compare study\n",
        f"`{' '.join(command[1:])}`: {wall:.0f} s "
        f"({wall / 180:.2f} of the 3-minute target), exit status {done.returncode}: {last}",
        "",
    ]


# ----------------------------------------------------------------------------------- profiles


def profiles_section(out: list[str]) -> None:
    try:
        from pyinstrument import Profiler
    except ImportError:
        out += ["## 5. Profiles\n", "pyinstrument is not installed (`pip install -e '.[bench]'`).", ""]
        return
    task = load_task("cyclic-square")
    paths = {
        "pseudoinverse, per-step solve (circle of 256)": lambda: make("pseudoinverse").solve(circle_steps(256), 0),
        "trajopt, circle of 1024 (build + solve)": lambda: make("trajopt").solve(circle_steps(1024), 0),
        "sequential-network, cyclic-square, one network": lambda: SequentialNetwork().solve(task, 0),
    }
    out.append("## 5. Profiles (pyinstrument, top of the call tree)\n")
    for label, fn in paths.items():
        profiler = Profiler(interval=0.001)
        profiler.start()
        fn()
        profiler.stop()
        text = profiler.output_text(unicode=False, color=False, show_all=False)
        lines = [line for line in text.splitlines() if line.strip() and "|" in line or line.startswith("`-")]
        out += [f"### {label}\n", "```", *lines[:28], "```", ""]


# ------------------------------------------------------------------------------------ targets


def targets_section(figures: dict[str, float], out: list[str]) -> None:
    """Issue #8's targets against this run's figures (a target whose figure was not measured in
    this run, e.g. with ``--no-compare`` or without the peers, says so)."""
    f = figures.get
    rows = [
        (
            "pseudoinverse per target <= 0.1 x pink with limits",
            f("pseudoinverse", np.nan) / f("pink", np.nan),
            0.1,
            "x pink",
        ),
        ("pseudoinverse per target <= 2 x ik_LM", f("pseudoinverse", np.nan) / f("ik_lm", np.nan), 2.0, "x ik_LM"),
        ("no pseudoinverse solution outside the bounds", f("pseudoinverse_outside", np.nan), 0.0, "share outside"),
        ("sequential-network < 150 us per trial, one network (1 thread)", 1e6 * f("learner_1_1", np.nan), 150.0, "us"),
        (
            "sequential-network < 5 us per network, 1000 batched (1 thread)",
            1e6 * f("learner_1_1000", np.nan),
            5.0,
            "us",
        ),
        ("trajopt: n = 256 solve after the build < 20 ms", 1e3 * f("trajopt_256", np.nan), 20.0, "ms"),
        ("compare study < 3 minutes", f("compare", np.nan), 180.0, "s"),
    ]
    out += [
        "## 6. Targets of issue #8, from the figures of this run\n",
        "| target | measured | met |",
        "|---|---:|---|",
    ]
    for name, value, limit, unit in rows:
        met = "not measured" if not np.isfinite(value) else ("yes" if value <= limit else "no")
        out.append(f"| {name} | {value:.3g} {unit} | {met} |")
    out += ["", "Why the targets not met are not, and where each method's floor lies: `benchmarks/README.md`.", ""]


# ---------------------------------------------------------------------------------------- main


def stamp() -> list[str]:
    import casadi
    import numba
    import pinocchio

    from workbench.provenance import environment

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
    return [
        f"Measured {datetime.datetime.now().isoformat(timespec='minutes')} at commit {machine['commit']}, "
        f"on {machine['cpu']} "
        f"(load average before the run: {load}; the machine is shared, so compare ratios, not seconds).",
        "",
        "Versions: " + ", ".join(versions) + ".",
        "",
    ]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="smaller sizes (a smoke run)")
    parser.add_argument("--no-compare", action="store_true", help="skip timing the compare study")
    parser.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "RESULTS.md")
    args = parser.parse_args()
    import warnings

    warnings.filterwarnings("ignore")
    out = ["# Benchmark results", "", "Written by `python benchmarks/run_all.py`.", ""] + stamp()
    figures: dict[str, float] = {}
    sections = [
        lambda: peers_section(200 if args.quick else 1000, out, figures),
        lambda: learner_section(args.quick, out, figures),
        lambda: growth_section(args.quick, out, figures),
    ]
    if not args.no_compare:
        sections.append(lambda: compare_section(out, figures))
    sections += [lambda: profiles_section(out), lambda: targets_section(figures, out)]
    for section in sections:
        section()
        print("\n".join(out[-3:]), flush=True)
    args.out.write_text("\n".join(out) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
