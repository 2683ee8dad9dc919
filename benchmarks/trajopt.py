"""Benchmark of trajopt: a circle of n buttons for Manipulator I, n = 4 ... 4096.

For each n: the NLP's build time, the time of one IPOPT solve after the build (median of
``--repeats``), IPOPT's iterations; for n <= 64 the same NLP (same objective, rows, bounds and exact
first derivatives from CasADi) through ``scipy.optimize.minimize(method="SLSQP")`` from the same
initial guess, with the time ratio and the objective difference. Prints a Markdown table.

    python benchmarks/trajopt.py [--sizes 4 16 64 256 1024 4096] [--repeats 3]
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

from methods.trajopt import TrajoptParams, _row_bounds, problem
from workbench.constraints import TargetConstraint
from workbench.standard_tasks import load_task
from workbench.task import Sequence, Task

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


def ipopt_solve(task: Task, repeats: int) -> dict:
    options = {"ipopt.tol": TrajoptParams().tolerance}
    start = time.perf_counter()
    built = problem(task, "ipopt", options)
    build = time.perf_counter() - start
    lbg, ubg = _row_bounds(task, {})
    times, result = [], None
    for _ in range(repeats):
        begin = time.perf_counter()
        result = built.solver(x0=initial_guess(task), lbx=built.lbz, ubx=built.ubz, lbg=lbg, ubg=ubg)
        times.append(time.perf_counter() - begin)
    stats = built.solver.stats()
    return {"build": build, "solve": statistics.median(times), "iterations": stats["iter_count"],
            "status": stats["return_status"], "objective": float(result["f"]), "built": built}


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
    result = minimize(objective, initial_guess(task), jac=True, method="SLSQP", constraints=constraints,
                      bounds=list(zip(built.lbz, built.ubz)), options={"maxiter": 2000, "ftol": 1e-12})
    return {"solve": time.perf_counter() - begin, "objective": float(result.fun), "iterations": result.nit,
            "success": bool(result.success)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[4, 16, 64, 256, 1024, 4096])
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    print(f"machine: {platform.processor() or platform.machine()}, python {platform.python_version()}, "
          f"casadi {ca.__version__}, scipy {scipy.__version__}, numpy {np.__version__}")
    print()
    print("| n | variables | build (s) | IPOPT solve (ms) | IPOPT iterations | status | "
          "SLSQP solve (ms) | SLSQP / IPOPT time | objective difference |")
    print("|---:|---:|---:|---:|---:|---|---:|---:|---:|")
    rows = []
    for n in args.sizes:
        task = circle_task(n)
        ip = ipopt_solve(task, args.repeats)
        line = (f"| {n} | {n * task.plant.dof} | {ip['build']:.3f} | {1e3 * ip['solve']:.1f} | {ip['iterations']} "
                f"| {ip['status']} |")
        if n <= 64:
            sq = slsqp_solve(task, ip["built"])
            line += (f" {1e3 * sq['solve']:.1f} | {sq['solve'] / ip['solve']:.0f}x | "
                     f"{sq['objective'] - ip['objective']:.2e} |")
        else:
            line += " | | |"
        print(line, flush=True)
        rows.append((n, ip["solve"]))
    sizes, times = np.array(rows).T
    big = sizes >= 64
    if big.sum() >= 2:
        slope = np.polyfit(np.log(sizes[big]), np.log(times[big]), 1)[0]
        print(f"\nsolve time ~ n^{slope:.2f} for n >= 64 (least squares in log-log)")


if __name__ == "__main__":
    main()
