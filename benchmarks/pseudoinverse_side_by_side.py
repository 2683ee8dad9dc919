"""``pseudoinverse`` of two checkouts side by side, in one run: sections 1 and 3 of RESULTS.md.

    python benchmarks/pseudoinverse_side_by_side.py --old /work/main [--rounds 2]

Each figure is taken in a fresh process with ``PYTHONPATH`` set to one checkout (``--old``, or this
one), old and new alternating, and the shortest of ``--rounds`` kept, so that the two see the same
machine load; pink and the raw ``ik_LM`` call are timed in the same run as the references. The
targets and tasks are those of ``run_all.py``: 1000 random reachable targets of Manipulator I
(seed 0) and circles of 4..4096 buttons.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SUCCESS = 1e-6
SIZES = (4, 16, 64, 256, 1024, 4096)


def worker(what: str) -> dict:
    """Measure ``what`` with the checkout on ``sys.path``; a dict of figures."""
    import numpy as np

    from workbench import load_task, make
    from workbench.model.constraints import TargetConstraint
    from workbench.model.task import Sequence, Task

    robot = load_task("cyclic-square").plant
    rng = np.random.default_rng(0)
    targets = robot.fk(rng.uniform(robot.lower, robot.upper, (1000, robot.dof)))
    kind, _, arg = what.partition(":")
    if kind == "solve":
        method = make(arg)
        tasks = [Task("target", robot, (Sequence("s", (TargetConstraint.build(t),)),)) for t in targets]
        method.solve(tasks[0], 0)
        start, cpu = time.perf_counter(), time.process_time()
        xs = [method.solve(task, 0).x for task in tasks]
        wall, cpu = (time.perf_counter() - start) / len(tasks), (time.process_time() - cpu) / len(tasks)
        x = np.array([x[0][0] if x else np.full(robot.dof, np.nan) for x in xs])
        error = np.linalg.norm(robot.fk(np.nan_to_num(x)) - targets, axis=1)
        outside = ~np.all(np.abs(x) <= 1.0, axis=1)
        return {
            "wall": wall,
            "cpu": cpu,
            "success": float(np.mean((error <= SUCCESS) & ~outside)),
            "outside": float(np.mean(outside)),
            "x": x.tolist(),
        }
    if kind == "ik_LM":
        from methods.peers.rtb_ik import chains

        chain = chains(robot)[0]
        mask = np.array([1.0, 1, 0, 0, 0, 0])
        goals = [np.eye(4) for _ in targets]
        for goal, t in zip(goals, targets):
            goal[:2, 3] = t
        start, cpu = time.perf_counter(), time.process_time()
        found = [chain.ets.ik_LM(g, q0=np.zeros(6), tol=0.5e-18, mask=mask) for g in goals]
        wall, cpu = (time.perf_counter() - start) / len(goals), (time.process_time() - cpu) / len(goals)
        q = np.array([f.q for f in found])
        lo, hi = robot.model.lowerPositionLimit, robot.model.upperPositionLimit
        outside = ~np.all((q >= lo - 1e-12) & (q <= hi + 1e-12), axis=1)
        tips = np.array([chain.ets.fkine(qq).t[:2] for qq in q])
        ok = (np.linalg.norm(tips - targets, axis=1) <= SUCCESS) & ~outside
        return {"wall": wall, "cpu": cpu, "success": float(ok.mean()), "outside": float(outside.mean())}
    if kind == "circle":
        sys.path.insert(0, str(Path(os.environ["PYTHONPATH"]) / "benchmarks"))
        import trajopt as trajopt_bench

        task = trajopt_bench.circle_task(int(arg))
        make("pseudoinverse").solve(trajopt_bench.circle_task(4), 0)  # imports and loads outside the timing
        times = []
        for _ in range(1 if int(arg) > 256 else 3):
            start = time.perf_counter()
            solution = make("pseudoinverse").solve(task, 0)
            times.append(time.perf_counter() - start)
        return {"wall": min(times), "x": np.concatenate(solution.x).tolist()}
    raise ValueError(what)


def measure(root: Path, what: str) -> dict:
    env = dict(os.environ, PYTHONPATH=str(root))
    done = subprocess.run(
        [sys.executable, __file__, "--worker", what], env=env, cwd="/tmp", capture_output=True, text=True, check=True
    )
    return json.loads(done.stdout.splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--old", type=Path, help="the checkout to compare with")
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--worker", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        print(json.dumps(worker(args.worker)))
        return
    import numpy as np

    whats = ["solve:pseudoinverse"] + [f"circle:{n}" for n in SIZES]
    best: dict = {}
    for _ in range(args.rounds):
        for what in whats + ["solve:pink", "ik_LM"]:
            sides = ("old", "new") if what in whats else ("new",)
            for side in sides:
                result = measure(args.old if side == "old" else ROOT, what)
                if (side, what) not in best or result["wall"] < best[side, what]["wall"]:
                    best[side, what] = result
    ref = best["old", "solve:pseudoinverse"]["wall"]
    print("| solver | time per solve (us) | ratio to old pseudoinverse | success | outside bounds |")
    print("|---|---:|---:|---:|---:|")
    for side, what, label in (
        ("old", "solve:pseudoinverse", "pseudoinverse, old"),
        ("new", "solve:pseudoinverse", "pseudoinverse, new"),
        ("new", "solve:pink", "pink"),
        ("new", "ik_LM", "ik_LM alone (raw call)"),
    ):
        r = best[side, what]
        print(f"| {label} | {1e6 * r['wall']:.1f} | {r['wall'] / ref:.3f} | {r['success']:.3f} | {r['outside']:.3f} |")
    new = best["new", "solve:pseudoinverse"]["wall"]
    print(
        f"\nnew pseudoinverse / pink: {new / best['new', 'solve:pink']['wall']:.3f}; "
        f"/ ik_LM: {new / best['new', 'ik_LM']['wall']:.2f}"
    )
    same = np.abs(np.array(best["old", "solve:pseudoinverse"]["x"]) - np.array(best["new", "solve:pseudoinverse"]["x"]))
    print(f"largest posture difference old - new over the 1000 targets: {np.nanmax(same):.2g}\n")
    print(
        "\n| pseudoinverse (s) | " + " | ".join(f"n={n}" for n in SIZES) + " | exponent (n >= 64) | ratio n=max / n=4 |"
    )
    print("|---|" + "---:|" * (len(SIZES) + 2))
    for side in ("old", "new"):
        seconds = [best[side, f"circle:{n}"]["wall"] for n in SIZES]
        k = float(np.polyfit(np.log(SIZES[2:]), np.log(seconds[2:]), 1)[0])
        print(
            f"| {side} | " + " | ".join(f"{s:.4g}" for s in seconds) + f" | {k:.2f} | {seconds[-1] / seconds[0]:.0f} |"
        )
    print(
        "| new / old | "
        + " | ".join(f"{best['new', f'circle:{n}']['wall'] / best['old', f'circle:{n}']['wall']:.3f}" for n in SIZES)
        + " | | |"
    )
    diffs = [
        np.abs(np.array(best["old", f"circle:{n}"]["x"]) - np.array(best["new", f"circle:{n}"]["x"])).max()
        for n in SIZES
    ]
    print("largest posture difference old - new per circle: " + ", ".join(f"{d:.2g}" for d in diffs))


if __name__ == "__main__":
    main()
