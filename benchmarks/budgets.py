"""Issue 31's budgets in one run: each figure beside its reference, measured side by side.

    python benchmarks/budgets.py [--targets N] [--jobs compare,paper,suite] [--jobs-venv DIR] [--out FILE]

1. **Per-target IK.** ``N`` (300) random reachable targets of Manipulator I (seed 0), each a
   one-step task from the centre posture: the pseudoinverse's ``solve`` against the Robotics
   Toolbox's raw C++ ``ETS.ik_LM`` at equal precision (``tol = 1/2 (1e-9)^2``, the pseudoinverse's
   tolerance 1e-9 on the error norm; joint limits; the centre posture as ``q0``), interleaved
   target by target (the user's view: median of the per-call times), and by blocks (every target
   solved in turn, the least of 5 passes, per target). Success: error <= 1e-9 within the bounds.
   Needs the ``peers`` extra (``pip install -e '.[bench]'``).
2. **The harness.** ``run(method, task, seed)`` minus ``solve`` for the pseudoinverse on one-step
   tasks and on circles of 16 and 256 buttons (medians, interleaved), as a multiple of the solve;
   and on the 256-step circle ``run(..., drift=True)`` (a study's row: the cycles performed again)
   against the solve.
3. **The batched learner.** Microseconds per network per learning trial of ``cyclic-square`` at
   1000 networks (``benchmarks/sequential_network.py``'s timing).
4. **The jobs** (``--jobs``): ``workbench run compare``, ``workbench run paper`` and the README's
   ``python -m pytest``, each in a subprocess on a fresh output folder, with the calibration
   workload (``benchmarks/calibration.py``) timed before and after: seconds here, the
   calibration's ratio to the quiet machine, and quiet-equivalent seconds against the budget.

Not part of the test suite. The output is a Markdown report (stdout, and ``--out``).
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "benchmarks")]

import numpy as np  # noqa: E402
from calibration import QUIET_SECONDS, calibrate, quiet_equivalent  # noqa: E402  (benchmarks/calibration.py)

from workbench import available, load_task, make, run  # noqa: E402
from workbench.model.constraints import TargetConstraint  # noqa: E402
from workbench.model.task import Sequence, Task  # noqa: E402

TOLERANCE = 1e-9
"""The precision both solvers are held to: the error norm, workspace units."""

BUDGETS = {"compare": 60.0, "paper": 45.0, "suite": 90.0}
"""Quiet-equivalent seconds each job may take on the 2-core machine (issue 31)."""

JOBS: dict[str, list[str]] = {
    "compare": ["{bin}/workbench", "run", "compare", "--fresh", "--quiet", "--out", "{out}/compare"],
    "paper": ["{bin}/workbench", "run", "paper", "--fresh", "--quiet", "--out", "{out}/paper"],
    "suite": ["{bin}/python", "-m", "pytest", "-q", "-p", "no:cacheprovider"],
}
"""Each job's command, run in ``--jobs-venv``'s ``bin`` (the README's install: the ``test`` extra,
without the peers, which would add their rows to ``compare``)."""


def one_step(task: Task, target: np.ndarray) -> Task:
    """A task of one step on ``task``'s plant: reach ``target``."""
    return Task("target", task.plant, (Sequence("s", (TargetConstraint.build(target),)),))


def circle(task: Task, n: int) -> Task:
    """A cyclic circle of ``n`` buttons (centre (0.3, 0), radius 0.2) on ``task``'s plant."""
    angles = np.linspace(0, 2 * np.pi, n, endpoint=False)
    points = np.array([0.3, 0.0]) + 0.2 * np.stack([np.cos(angles), np.sin(angles)], 1)
    sequence = Sequence("circle", tuple(TargetConstraint.build(y) for y in points), cyclic=True)
    return dataclasses.replace(task, name=f"circle-{n}", sequences=(sequence,))


def timed(fn: Callable[[], object]) -> float:
    """Seconds of one call of ``fn``."""
    begin = time.perf_counter()
    fn()
    return time.perf_counter() - begin


def per_target(n_targets: int, out: list[str]) -> dict[str, float]:
    """Section 1: the pseudoinverse against raw ``ik_LM``, interleaved and by blocks."""
    base = load_task("cyclic-square")
    robot = base.plant
    targets = robot.fk(np.random.default_rng(0).uniform(robot.lower, robot.upper, (n_targets, robot.dof)))
    tasks = [one_step(base, t) for t in targets]
    method = make("pseudoinverse")
    method.setup(tasks[0])
    out.append(f"## 1. Per-target IK: {n_targets} random reachable targets of Manipulator I, from the centre\n")
    if "rtb-lm" not in available():
        out.append("The Robotics Toolbox is not installed (`pip install -e '.[bench]'`): no reference.\n")
        return {}
    from methods.peers.rtb_ik import chains

    chain = chains(robot)[0]
    mask, q0 = np.array([1.0, 1, 0, 0, 0, 0]), robot.to_joint(0.5 * (robot.lower + robot.upper))
    goals = [np.eye(4) for _ in targets]
    for goal, target in zip(goals, targets):
        goal[:2, 3] = target

    def ik_lm(goal: np.ndarray):
        return chain.ets.ik_LM(goal, q0=q0, tol=0.5 * TOLERANCE**2, mask=mask, joint_limits=True)

    ik_lm(goals[0]), method.solve(tasks[0], 0)  # imports and caches outside the timing
    ours, theirs = [], []
    for task, goal in zip(tasks, goals):
        ours.append(timed(lambda: method.solve(task, 0)))
        theirs.append(timed(lambda: ik_lm(goal)))
    blocks = {
        "pseudoinverse": min(timed(lambda: [method.solve(t, 0) for t in tasks]) for _ in range(5)) / n_targets,
        "ik_LM": min(timed(lambda: [ik_lm(g) for g in goals]) for _ in range(5)) / n_targets,
    }
    x = np.array([method.solve(t, 0).x[0][0] for t in tasks])
    ours_ok = np.linalg.norm(robot.fk(x) - targets, axis=1) <= TOLERANCE
    q = np.array([ik_lm(g).q for g in goals])
    lo, hi = robot.model.lowerPositionLimit, robot.model.upperPositionLimit
    inside = np.all((q >= lo - 1e-12) & (q <= hi + 1e-12), axis=1)
    tips = np.array([chain.ets.fkine(row).t[:2] for row in q])
    theirs_ok = (np.linalg.norm(tips - targets, axis=1) <= TOLERANCE) & inside
    interleaved = statistics.median(ours) / statistics.median(theirs)
    out += [
        "| | pseudoinverse (us) | raw ik_LM (us) | ratio | budget |",
        "|---|---:|---:|---:|---:|",
        f"| interleaved, median per call | {1e6 * statistics.median(ours):.1f} | "
        f"{1e6 * statistics.median(theirs):.1f} | {interleaved:.2f} | <= 1.0 |",
        f"| by blocks, least of 5 passes | {1e6 * blocks['pseudoinverse']:.1f} | {1e6 * blocks['ik_LM']:.1f} | "
        f"{blocks['pseudoinverse'] / blocks['ik_LM']:.2f} | |",
        f"| targets met (error <= {TOLERANCE:g} within the bounds) | {ours_ok.sum()} | {theirs_ok.sum()} | | |",
        "",
    ]
    return {"solve_us": 1e6 * statistics.median(ours), "interleaved": interleaved}


def harness(out: list[str], repeats: int = 30) -> dict[str, float]:
    """Section 2: ``run`` minus ``solve`` at 1, 16 and 256 steps, and drift on the 256 circle."""
    base = load_task("cyclic-square")
    method = make("pseudoinverse")
    method.setup(base)
    rng = np.random.default_rng(1)
    single = [one_step(base, y) for y in base.plant.fk(rng.uniform(-1, 1, (repeats, base.plant.dof)))]
    cases = {1: single, 16: [circle(base, 16)] * repeats, 256: [circle(base, 256)] * max(5, repeats // 3)}
    out += [
        "## 2. The harness: `run` minus `solve`, pseudoinverse (medians, interleaved)\n",
        "| steps | solve (us) | run (us) | harness (us) | harness / solve | budget |",
        "|---:|---:|---:|---:|---:|---:|",
    ]
    figures: dict[str, float] = {}
    for n, tasks in cases.items():
        run(method, tasks[0], 0)
        solves, runs = [], []
        for task in tasks:
            solves.append(timed(lambda: method.solve(task, 0)))
            runs.append(timed(lambda: run(method, task, 0)))
        solve, whole = statistics.median(solves), statistics.median(runs)
        figures[f"harness_{n}"] = (whole - solve) / solve
        out.append(
            f"| {n} | {1e6 * solve:.1f} | {1e6 * whole:.1f} | {1e6 * (whole - solve):.1f} | "
            f"{(whole - solve) / solve:.2f} | <= 0.5 |"
        )
    task = cases[256][0]
    solves, drifts, repeats_s = [], [], []
    for _ in range(5):
        solves.append(timed(lambda: method.solve(task, 0)))
        begin = time.perf_counter()
        row = run(method, task, 0, drift=True)
        drifts.append(time.perf_counter() - begin)
        repeats_s.append(row.repeat_s)
    ratio = statistics.median(drifts) / statistics.median(solves)
    figures["drift_256"] = ratio
    out += [
        "",
        f"On the 256-step circle, a study's row (`run(..., drift=True)`, the cycles performed again for `drift`): "
        f"{1e3 * statistics.median(drifts):.2f} ms against a {1e3 * statistics.median(solves):.2f} ms solve, "
        f"{ratio:.2f}x (budget 2x), of which `repeat_s` {1e3 * statistics.median(repeats_s):.2f} ms.",
        "",
    ]
    return figures


def learner(out: list[str]) -> dict[str, float]:
    """Section 3: the batched learner's microseconds per network at 1000 networks, on one Torch
    thread as a study's workers run it (``OMP_NUM_THREADS`` set in :func:`main` comes too late
    once Torch is imported: at 07:20 on 2026-12-24, beside a CI run, Torch's own threads made it
    100 us instead of about 12)."""
    import torch
    from sequential_network import time_trials  # benchmarks/sequential_network.py

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        per_trial, _ = time_trials(1000, 100, 3)
    finally:
        torch.set_num_threads(threads)
    us = 1e6 * per_trial / 1000
    out += [
        "## 3. The batched learner: cyclic-square, 1000 networks, 100 trials (median of 3)\n",
        f"{us:.2f} us per network per trial (budget 5).",
        "",
    ]
    return {"learner_us": us}


def jobs(names: list[str], venv: Path, out: list[str]) -> dict[str, float]:
    """Section 4: each job in a subprocess of ``venv``, the calibration before and after it."""
    out += [
        "## 4. The jobs, with the calibration workload timed before and after each\n",
        f"Calibration: `benchmarks/calibration.py`, {QUIET_SECONDS:.2f} s on the quiet machine. "
        f"Jobs run in the venv `{venv}`.\n",
        "| job | seconds here | calibration before / after (s) | slower by | quiet-equivalent (s) | budget (s) |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    figures: dict[str, float] = {}
    env = dict(os.environ, OMP_NUM_THREADS=os.environ.get("OMP_NUM_THREADS", "1"))
    for name in names:
        with tempfile.TemporaryDirectory() as folder:
            before = calibrate()
            command = [part.format(out=folder, bin=venv / "bin") for part in JOBS[name]]
            begin = time.perf_counter()
            done = subprocess.run(command, cwd=ROOT, env=env, capture_output=True, text=True)
            seconds = time.perf_counter() - begin
            after = calibrate()
        calibration = statistics.fmean((before, after))
        quiet = quiet_equivalent(seconds, calibration)
        figures[name] = quiet
        status = "" if done.returncode == 0 else f" (exit status {done.returncode})"
        out.append(
            f"| `{' '.join(JOBS[name][:3]).replace('{bin}/', '')}`{status} | {seconds:.1f} | "
            f"{before:.2f} / {after:.2f} | {calibration / QUIET_SECONDS:.2f} | {quiet:.1f} | {BUDGETS[name]:.0f} |"
        )
    out.append("")
    return figures


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--targets", type=int, default=300)
    parser.add_argument("--jobs", default="compare,paper,suite", help="comma-separated, or '' for none")
    parser.add_argument("--out", type=Path)
    parser.add_argument(
        "--jobs-venv", type=Path, default=Path(sys.prefix), help="the venv whose workbench and python run the jobs"
    )
    args = parser.parse_args()
    names = [name for name in args.jobs.split(",") if name]
    if unknown := set(names) - set(JOBS):
        parser.error(f"unknown jobs: {', '.join(sorted(unknown))} (known: {', '.join(JOBS)})")
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    out = [
        f"# Issue 31's budgets, {time.strftime('%Y-%m-%d %H:%M')}\n",
        f"{os.cpu_count()} cores; load average before: {', '.join(f'{x:.2f}' for x in os.getloadavg())}; "
        f"calibration now {calibrate():.2f} s (quiet {QUIET_SECONDS:.2f} s).\n",
    ]
    per_target(args.targets, out)
    harness(out)
    learner(out)
    if names:
        jobs(names, args.jobs_venv, out)
    text = "\n".join(out)
    print(text)
    if args.out:
        args.out.write_text(text + "\n")


if __name__ == "__main__":
    main()
