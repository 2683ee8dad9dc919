"""Benchmark of trajopt: a circle of n buttons for Manipulator I, n = 4 ... 4096.

For each n: the NLP's build time (wall clock and this process's CPU time, which other jobs on a
loaded machine disturb less); one IPOPT solve after the build from the zero posture at every
step (median of ``--repeats``), its iterations and objective; for n <= 64 the same NLP (same
objective, rows, bounds and exact first derivatives from CasADi) through
``scipy.optimize.minimize(method="SLSQP")`` from the same initial guess, with the time ratio and
the objective difference; and IPOPT from ``--corners`` of trajopt's own starts (corner starts of
seeds 0, 1, ...): median solve time and iterations, and the best objective. IPOPT runs with
trajopt's defaults (``tolerance``, ``mu_strategy``; ``--mu-strategy`` overrides the latter).
Prints a Markdown table.

The zero start is symmetric under the mirror image y -> -y with the sequence reversed, and so is
every iterate from it: IPOPT ends on the symmetric stationary point, a saddle (the Hessian of the
Lagrangian has negative curvature along the constraints there), which is why its objective is
higher than from the corner starts: time it for continuity, judge trajopt by the corner starts.

    python -m benchmarks.trajopt [--sizes 4 16 64 256 1024 4096] [--repeats 3] [--corners 3] [--mu-strategy monotone]
"""

from __future__ import annotations

import argparse
import platform
import statistics
import time

import casadi as ca
import numpy as np
import scipy
from scipy.optimize import minimize

from methods.trajopt import TrajoptParams, _random_trajectory, _row_bounds, problem
from workbench.model.constraints import TargetConstraint
from workbench.model.standard_tasks import load_task
from workbench.model.task import Sequence, Task

CENTRE, RADIUS = np.array([0.3, 0.0]), 0.2  # workspace units


def circle_task(n: int) -> Task:
    """n buttons evenly on a circle, counterclockwise, cyclic."""
    angles = 2 * np.pi * np.arange(n) / n
    buttons = CENTRE + RADIUS * np.column_stack([np.cos(angles), np.sin(angles)])
    plant = load_task("cyclic-square").plant
    steps = tuple(TargetConstraint.build(b) for b in buttons)
    return Task(f"circle-{n}", plant, (Sequence("circle", steps, cyclic=True),))


def initial_guess(task: Task) -> np.ndarray:
    """The same start for both solvers: every step at the zero posture (q = 0)."""
    return np.zeros(task.n_steps * task.plant.dof)


def ipopt_options(mu_strategy: str) -> dict:
    """trajopt's IPOPT options: its tolerance and barrier rule."""
    return {"ipopt.tol": TrajoptParams().tolerance, "ipopt.mu_strategy": mu_strategy}


def ipopt_solve(task: Task, repeats: int, mu_strategy: str) -> dict:
    start, cpu = time.perf_counter(), time.process_time()
    built = problem(task, "ipopt", ipopt_options(mu_strategy))
    build, build_cpu = time.perf_counter() - start, time.process_time() - cpu
    lbg, ubg = _row_bounds(task, {})
    times, result = [], None
    for _ in range(repeats):
        begin = time.perf_counter()
        result = built.solver(x0=initial_guess(task), lbx=built.lbz, ubx=built.ubz, lbg=lbg, ubg=ubg)
        times.append(time.perf_counter() - begin)
    stats = built.solver.stats()
    return {
        "build": build,
        "build_cpu": build_cpu,
        "solve": statistics.median(times),
        "iterations": stats["iter_count"],
        "status": stats["return_status"],
        "objective": float(result["f"]),
        "built": built,
    }


def corner_solves(task: Task, built, corners: int) -> dict:
    """IPOPT from trajopt's corner starts of seeds ``0 .. corners - 1``: median time and iterations,
    the best objective and the statuses."""
    lbg, ubg = _row_bounds(task, {})
    plant = task.plant
    times, iterations, objectives, statuses = [], [], [], set()
    for seed in range(corners):
        x0 = _random_trajectory(np.random.default_rng(seed), plant.lower, plant.upper, [task.n_steps])
        begin = time.perf_counter()
        result = built.solver(x0=built.to_z(x0).ravel(), lbx=built.lbz, ubx=built.ubz, lbg=lbg, ubg=ubg)
        times.append(time.perf_counter() - begin)
        stats = built.solver.stats()
        iterations.append(stats["iter_count"])
        objectives.append(float(result["f"]))
        statuses.add(stats["return_status"])
    return {
        "solve": statistics.median(times),
        "iterations": statistics.median(iterations),
        "objective": min(objectives),
        "status": ", ".join(sorted(statuses)),
    }


def slsqp_solve(task: Task, built) -> dict:
    """The same NLP through SciPy's SLSQP with CasADi's exact gradients and Jacobians."""
    z = built.nlp["x"]
    f = ca.Function("f", [z], [built.nlp["f"], ca.gradient(built.nlp["f"], z)])
    g = ca.Function("g", [z], [built.nlp["g"], ca.jacobian(built.nlp["g"], z)])
    lbg, ubg = _row_bounds(task, {})
    eq = lbg == ubg

    def objective(v):
        value, grad = f(v)
        return float(value), np.asarray(grad).ravel()

    def rows(v):
        return np.asarray(g(v)[0]).ravel()

    def rows_jac(v):
        return np.asarray(g(v)[1].full())

    constraints = [{"type": "eq", "fun": lambda v: rows(v)[eq] - lbg[eq], "jac": lambda v: rows_jac(v)[eq]}]
    begin = time.perf_counter()
    result = minimize(
        objective,
        initial_guess(task),
        jac=True,
        method="SLSQP",
        constraints=constraints,
        bounds=list(zip(built.lbz, built.ubz)),
        options={"maxiter": 2000, "ftol": 1e-12},
    )
    return {
        "solve": time.perf_counter() - begin,
        "objective": float(result.fun),
        "iterations": result.nit,
        "success": bool(result.success),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[4, 16, 64, 256, 1024, 4096])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--corners", type=int, default=3)
    parser.add_argument("--mu-strategy", default=TrajoptParams().mu_strategy, choices=["adaptive", "monotone"])
    args = parser.parse_args()
    print(
        f"machine: {platform.processor() or platform.machine()}, python {platform.python_version()}, "
        f"casadi {ca.__version__}, scipy {scipy.__version__}, numpy {np.__version__}; "
        f"IPOPT mu_strategy {args.mu_strategy}"
    )
    print()
    print(
        "| n | variables | build (s) | build CPU (s) | IPOPT solve (ms) | IPOPT iterations | status | objective | "
        "SLSQP solve (ms) | SLSQP / IPOPT time | objective difference | "
        "corner starts: solve (ms) | iterations | best objective | status |"
    )
    print("|---:|---:|---:|---:|---:|---:|---|---:|---:|---:|---:|---:|---:|---:|---|")
    rows = []
    for n in args.sizes:
        task = circle_task(n)
        ip = ipopt_solve(task, args.repeats, args.mu_strategy)
        line = (
            f"| {n} | {n * task.plant.dof} | {ip['build']:.3f} | {ip['build_cpu']:.3f} | {1e3 * ip['solve']:.1f} "
            f"| {ip['iterations']} | {ip['status']} | {ip['objective']:.6f} |"
        )
        if n <= 64:
            sq = slsqp_solve(task, ip["built"])
            line += (
                f" {1e3 * sq['solve']:.1f} | {sq['solve'] / ip['solve']:.0f}x | "
                f"{sq['objective'] - ip['objective']:.2e} |"
            )
        else:
            line += " | | |"
        if args.corners > 0:
            co = corner_solves(task, ip["built"], args.corners)
            line += f" {1e3 * co['solve']:.1f} | {co['iterations']:g} | {co['objective']:.6f} | {co['status']} |"
        else:
            line += " | | | |"
        print(line, flush=True)
        rows.append((n, ip["solve"]))
    sizes, times = np.array(rows).T
    big = sizes >= 64
    if big.sum() >= 2:
        slope = np.polyfit(np.log(sizes[big]), np.log(times[big]), 1)[0]
        print(f"\nzero-start solve time ~ n^{slope:.2f} for n >= 64 (least squares in log-log)")


if __name__ == "__main__":
    main()
