"""Trajectory optimisation of eq. (12) with CasADi and IPOPT: the reference optimum.

The sequential imitation problem as one nonlinear program over every step of every sequence:

    minimise    sum_j [ 1/2 sum_i (d_i - d_{i-1})^T Lambda G (d_i - d_{i-1})   (closing step if cyclic)
                        + gamma sum_i |x_i - x0|^2 + sum_criteria 1/2 g0 sum_i (k(x_i) - k*)^2 ]
    subject to  lo_i <= c(x_i) <= hi_i        every step's configurational constraint
                lo   <= k(x_i) <= hi          the task's hard constraints on x
                lower <= x_i <= upper         the articulatory bounds

The objective is :func:`workbench.metrics.temporal_cost`, term by term, so the returned trajectory
is scored by the same functional it minimised. Each constraint kind enters through the bounds of
one row per component: ``eq`` as ``lo = hi = y*``, ``le``/``ge``/``range`` as one-sided or
two-sided bounds, ``free`` as ``(-inf, inf)`` (IPOPT drops it). Because the targets live only in
those bounds, one built NLP serves every target, seed and start of the same task shape.

Decision variables. For a Pinocchio robot they are the joint coordinates ``q`` of every step, with
the articulatory map written symbolically (``x = sin(q)`` for the revolute units,
``x = q / 0.5`` for the base): forward kinematics in ``q`` is smooth everywhere, whereas in ``x``
its derivative ``1 / sqrt(1 - x^2)`` is unbounded at the bounds and ``asin`` is undefined a
round-off beyond them, where IPOPT's bound relaxation may step. The box on ``x`` maps to a box on
``q`` (the maps are monotonic). For other plants the variables are ``x`` itself.

Closest-endpoint buttons (Manipulator II). The constraint "the nearer endpoint touches the button"
is a disjunction; it is solved exactly by enumeration: every assignment of buttons to endpoints is
one choice of row bounds for the same NLP, so with ``assignment = "enumerate"`` every assignment
is solved from every start (while there are at most ``max_assignments``) and the smoothest
feasible trajectory wins. With ``assignment = "initial"`` each start keeps the assignment that is
nearest at its initial guess. A button pressed by the assigned endpoint is pressed by the nearer
one too, so the workbench's closest-endpoint error of the result is zero.

Starts. ``starts`` initial trajectories are drawn from the seed. By default (``start =
"corner"``) each holds one corner of the articulatory box (every unit at its lower or upper
bound, each with probability 1/2) at every step of a sequence, each sequence drawing its own: a
constant sequence costs nothing in the smoothness term, so the solver starts at the smooth end
and has only to meet the constraints, and the optima of the standard tasks fold the arm with
revolute units at their bounds, the sign pattern picking the basin. On ``cyclic-square`` a
corner start reaches the best known optimum (smoothness 0.5260) about 5 times as often as a
start with every step uniform over the box (``start = "uniform"``; measured over 150 starts
each: 14% against 3%). ``solve(task, seed, initial=xs)`` adds a given trajectory (for example
another method's solution) as one more start. The best feasible start (largest constraint
violation at most ``feasibility_tolerance``) with the lowest objective is returned; if none is
feasible, the least infeasible one, with the solver's return status in the message.
"""

from __future__ import annotations

import hashlib
import itertools
import time
from collections import OrderedDict
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from workbench.constraints import ButtonConstraint
from workbench.method import HistoryRecord, Method, Solution
from workbench.registry import register
from workbench.task import Task

QUIET = {"ipopt": {"ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False}}
"""Output switches only (no tuning): solvers print nothing unless options say otherwise."""

CACHE_SIZE = 32


@dataclass(frozen=True)
class TrajoptParams:
    """Parameters of :class:`Trajopt`.

    Attributes:
        solver: A CasADi ``nlpsol`` plugin (``ipopt``, ``sqpmethod``, ...).
        options: ``nlpsol`` options, passed through untouched over the quiet-output defaults
            and ``tolerance`` (e.g. ``{"ipopt.max_iter": 500, "ipopt.linear_solver": "ma27"}``).
        tolerance: IPOPT's convergence tolerance ``ipopt.tol`` unless ``options`` sets it.
            IPOPT's own default, 1e-8, leaves a variable that sits on a bound with a zero
            multiplier (toy-linear's ``x3 = 0`` at the first step) only about ``sqrt(mu)`` =
            6e-5 from it (2e-7 at 1e-13); a reference optimum should be tighter than the
            methods it judges.
        mu_strategy: IPOPT's barrier update ``ipopt.mu_strategy`` unless ``options`` sets it.
            ``adaptive`` (not IPOPT's default, ``monotone``): from the random starts the
            monotone rule drives the barrier parameter to its floor near the first stationary
            point, often a saddle, and then crawls out of it with short steps; the adaptive rule
            took about half the iterations on the benchmark circle (n = 64, 256), reached
            smoother optima at n >= 256, and cut the ``compare`` study's trajopt time by a third,
            with every task's median as smooth or smoother (``benchmarks/README.md``).
        starts: Random initial trajectories drawn from the seed, >= 1.
        start: How each is drawn: a ``corner`` of the articulatory box held at every step, or
            every step ``uniform`` over the box.
        assignment: Closest-endpoint buttons: ``enumerate`` every assignment, or keep each
            start's ``initial`` nearest endpoints.
        max_assignments: Enumerate only while there are at most this many assignments.
        feasibility_tolerance: Largest constraint violation of a feasible start (target units).
    """

    solver: str = "ipopt"
    options: dict[str, Any] = field(default_factory=dict)
    tolerance: float = 1e-13
    mu_strategy: Literal["adaptive", "monotone"] = "adaptive"
    starts: int = 8
    start: Literal["corner", "uniform"] = "corner"
    assignment: Literal["enumerate", "initial"] = "enumerate"
    max_assignments: int = 64
    feasibility_tolerance: float = 1e-6

    def __post_init__(self) -> None:
        if not self.tolerance > 0:
            raise ValueError(f"tolerance must be > 0, got {self.tolerance}")
        if self.starts < 1:
            raise ValueError(f"starts must be >= 1, got {self.starts}")
        if self.mu_strategy not in ("adaptive", "monotone"):
            raise ValueError(f"mu_strategy must be 'adaptive' or 'monotone', got {self.mu_strategy!r}")
        if self.start not in ("corner", "uniform"):
            raise ValueError(f"start must be 'corner' or 'uniform', got {self.start!r}")
        if self.assignment not in ("enumerate", "initial"):
            raise ValueError(f"assignment must be 'enumerate' or 'initial', got {self.assignment!r}")
        if self.max_assignments < 1:
            raise ValueError(f"max_assignments must be >= 1, got {self.max_assignments}")
        if not self.feasibility_tolerance > 0:
            raise ValueError(f"feasibility_tolerance must be > 0, got {self.feasibility_tolerance}")
        if not isinstance(self.options, dict):
            raise ValueError(f"options must be a dict, got {self.options!r}")


def _in_joint_space(plant) -> bool:
    """Whether the NLP's variables are joint coordinates: for plants with an articulation map
    and a joint-space CasADi function (Pinocchio robots); otherwise they are ``x`` itself."""
    return hasattr(plant, "casadi_joint_fk") and hasattr(plant, "articulation")


class Problem:
    """The NLP of one task shape, built once: decision variables, objective, constraint rows.

    Attributes:
        solver: The CasADi ``nlpsol`` function.
        lbz, ubz: Simple bounds of the decision variables, ``(dof * N,)``.
        build_s: Seconds spent building it.
    """

    def __init__(self, task: Task, solver: str, options: dict[str, Any]) -> None:
        import casadi as ca

        start = time.perf_counter()
        plant, dof = task.plant, task.plant.dof
        counts = [len(s) for s in task.sequences]
        total = sum(counts)

        # -- decision variables: one column per step (joint coordinates for robots) ------------
        z = ca.SX.sym("z", dof)
        if _in_joint_space(plant):
            x_of_z = ca.Function("x", [z], [plant.articulation.casadi_to_articulatory(z)])
            y_of_z = plant.casadi_joint_fk()
            lower, upper = plant.articulation.joint_limits(plant.lower, plant.upper)
            d_of_z = ca.Function("d", [z], [z if task.smoothness.domain == "joint" else x_of_z(z)])
        else:
            x_of_z = ca.Function("x", [z], [z])
            y_of_z = plant.casadi_fk()
            lower, upper = plant.lower, plant.upper
            d_of_z = x_of_z
        Z = ca.SX.sym("Z", dof, total)
        X = x_of_z.map(total)(Z)  # (dof, N)
        D = d_of_z.map(total)(Z)
        Y = y_of_z.map(total)(Z)  # (target_dim, N)

        # -- objective: the task's temporal constraint and criteria (metrics.temporal_cost) -----
        W = ca.DM(task.smoothness.matrix(dof))
        spec = task.smoothness
        objective = 0
        first = 0
        for count, sequence in zip(counts, task.sequences):
            block = D[:, first:first + count]
            steps = block[:, 1:] - block[:, :-1]  # (dof, count - 1): d_i - d_{i-1}
            if sequence.cyclic and count > 1:
                steps = ca.horzcat(steps, block[:, 0] - block[:, -1])
            objective += 0.5 * ca.sum1(ca.sum2(steps * ca.mtimes(W, steps)))
            if spec.posture_weight > 0:
                offsets = X[:, first:first + count] - ca.repmat(ca.DM(spec.posture), 1, count)
                objective += spec.posture_weight * ca.sumsqr(offsets)
            for i in range(first, first + count):
                for criterion in task.criteria:
                    k = criterion.function.casadi(X[:, i])
                    objective += criterion.gain.initial * 0.5 * ca.sumsqr(k - criterion.target)
            first += count

        # -- constraint rows: c(x_i) per step, then the hard constraints' k(x_i) ---------------
        rows = [ca.vec(Y)]
        for hard in task.constraints:
            rows.append(ca.vec(ca.horzcat(*[hard.function.casadi(X[:, i]) for i in range(total)])))
        nlp = {"x": ca.vec(Z), "f": objective, "g": ca.vertcat(*rows)}
        self.nlp = nlp  # the symbolic problem, for benchmarks against other solvers
        self.objective = ca.Function("objective", [nlp["x"]], [objective])
        self.solver = ca.nlpsol("trajopt", solver, nlp, {**QUIET.get(solver, {}), **options})
        self.x_of_z = x_of_z.map(total)
        self.to_z = plant.to_joint if _in_joint_space(plant) else (lambda x: np.asarray(x))
        self.lbz = np.tile(lower, total)
        self.ubz = np.tile(upper, total)
        self.build_s = time.perf_counter() - start


_problems: OrderedDict[str, Problem] = OrderedDict()


def _signature(task: Task, solver: str, options: dict[str, Any]) -> str:
    """A key for the NLP's shape: everything that changes it except the targets (bounds)."""
    plant = task.plant
    fk = plant.casadi_joint_fk() if _in_joint_space(plant) else plant.casadi_fk()
    spec = task.smoothness
    parts: list[Any] = [
        type(plant).__name__, plant.dof, plant.target_dim, plant.lower, plant.upper, fk.serialize(),
        [(len(s), s.cyclic) for s in task.sequences],
        spec.matrix(plant.dof), spec.domain, spec.posture, spec.posture_weight,
        [(type(h.function).__name__, vars(h.function)) for h in task.constraints],
        [(type(c.function).__name__, vars(c.function), c.target, c.gain.initial) for c in task.criteria],
        solver, sorted(options.items()),
    ]
    return hashlib.sha256(repr(parts).encode()).hexdigest()


def problem(task: Task, solver: str = "ipopt", options: dict[str, Any] | None = None) -> Problem:
    """The built NLP for ``task``'s shape, from a small cache (built on first use)."""
    options = options or {}
    key = _signature(task, solver, options)
    if key in _problems:
        _problems.move_to_end(key)
        return _problems[key]
    built = Problem(task, solver, options)
    _problems[key] = built
    if len(_problems) > CACHE_SIZE:
        _problems.popitem(last=False)
    return built


def _row_bounds(task: Task, choice: dict[tuple[int, int], int]) -> tuple[np.ndarray, np.ndarray]:
    """``lbg, ubg`` of every constraint row, with buttons assigned by ``choice[(j, i)]``."""
    lows, highs = [], []
    for j, sequence in enumerate(task.sequences):
        for i, step in enumerate(sequence.steps):
            if isinstance(step, ButtonConstraint):
                step = step.choice(choice[(j, i)])
            lows.append(step.lower)
            highs.append(step.upper)
    lbg, ubg = [np.concatenate(lows)], [np.concatenate(highs)]
    for hard in task.constraints:
        lbg.append(np.tile(hard.constraint.lower, task.n_steps))
        ubg.append(np.tile(hard.constraint.upper, task.n_steps))
    return np.concatenate(lbg), np.concatenate(ubg)


def _first_line(error: Exception) -> str:
    return str(error).strip().splitlines()[0] if str(error).strip() else type(error).__name__


def _box(lower: np.ndarray, upper: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The finite box starts are drawn from: the articulatory bounds, with an unbounded unit
    given [-1, 1] (shifted inside a one-sided bound)."""
    lo = np.where(np.isfinite(lower), lower, np.where(np.isfinite(upper), np.minimum(upper, 1.0) - 2.0, -1.0))
    hi = np.where(np.isfinite(upper), upper, lo + 2.0)
    return lo, hi


def _random_trajectory(rng: np.random.Generator, lower: np.ndarray, upper: np.ndarray, counts: list[int],
                       start: str = "corner") -> np.ndarray:
    """Postures for sequences of ``counts`` steps from ``rng``: for each sequence one corner of
    the box at every step (``corner``), or every step uniform over the box (``uniform``)."""
    lo, hi = _box(lower, upper)
    if start == "corner":
        return np.vstack([np.repeat(np.where(rng.random(lo.shape[0]) < 0.5, lo, hi)[None, :], count, axis=0)
                          for count in counts])
    return rng.uniform(lo, hi, (sum(counts), lower.shape[0]))


def _button_steps(task: Task) -> list[tuple[int, int]]:
    return [(j, i) for j, s in enumerate(task.sequences) for i, step in enumerate(s.steps)
            if isinstance(step, ButtonConstraint)]


@register("trajopt")
class Trajopt(Method):
    """CasADi/IPOPT trajectory optimisation of eq. (12): the smoothest trajectory that meets
    every constraint."""

    Params = TrajoptParams

    def solve(self, task: Task, seed: int, initial: list[np.ndarray] | None = None) -> Solution:
        """Solve ``task`` from ``starts`` random trajectories (and ``initial``, if given)."""
        p = self.params
        options = p.options
        if p.solver == "ipopt":
            options = {"ipopt.tol": p.tolerance, "ipopt.mu_strategy": p.mu_strategy, **p.options}
        try:
            built = problem(task, p.solver, options)
        except RuntimeError as error:  # CasADi refuses the solver name or an option
            return Solution(x=[], status="failed", message=f"{p.solver}: {_first_line(error)}")
        rng = np.random.default_rng(seed)
        plant = task.plant
        counts = [len(s) for s in task.sequences]
        starts = [_random_trajectory(rng, plant.lower, plant.upper, counts, p.start)
                  for _ in range(p.starts)]
        if initial is not None:
            starts.append(np.clip(np.vstack([np.asarray(x, dtype=float) for x in initial]), plant.lower, plant.upper))
        buttons = _button_steps(task)
        enumerate_all = p.assignment == "enumerate" and len(plant.endpoints) ** len(buttons) <= p.max_assignments
        runs = []
        solve_s = 0.0
        for x0 in starts:
            for choice in self._choices(task, buttons, x0, enumerate_all):
                lbg, ubg = _row_bounds(task, choice)
                begin = time.perf_counter()
                try:
                    result = built.solver(x0=built.to_z(x0).ravel(), lbx=built.lbz, ubx=built.ubz,
                                          lbg=lbg, ubg=ubg)
                except RuntimeError as error:  # the solver crashed (e.g. a NaN in an evaluation)
                    return Solution(x=[], status="failed", message=f"{p.solver}: {_first_line(error)}")
                solve_s += time.perf_counter() - begin
                g = np.asarray(result["g"]).ravel()
                violation = float(np.max(np.maximum(lbg - g, g - ubg), initial=0.0))
                runs.append((violation, float(result["f"]), result, built.solver.stats()))
        feasible = [r for r in runs if r[0] <= p.feasibility_tolerance]
        violation, _, best, stats = min(feasible, key=lambda r: r[1]) if feasible else min(runs, key=lambda r: r[0])
        x = np.asarray(built.x_of_z(np.asarray(best["x"]).reshape(-1, plant.dof).T)).T
        x = np.clip(x, plant.lower, plant.upper)  # IPOPT may relax a bound by round-off
        iterations = stats.get("iterations", {})
        history = [
            HistoryRecord(k + 1, float(err), float("nan"), float(obj))
            for k, (err, obj) in enumerate(zip(iterations.get("inf_pr", []), iterations.get("obj", [])))
        ]
        message = "" if feasible else (
            f"{p.solver}: {stats.get('return_status', 'unknown')}; no start met the constraints "
            f"(least violation {violation:.3g})"
        )
        return Solution(
            x=list(np.split(x, np.cumsum(counts)[:-1])),
            history=history,
            message=message,
            info={
                "build_s": built.build_s, "solve_s": solve_s, "solves": len(runs),
                "feasible_solves": len(feasible),
                "objective": float(built.objective(built.to_z(x).ravel())),  # the NLP's f at x
                "return_status": stats.get("return_status", ""), "solver_iterations": stats.get("iter_count"),
            },
        )

    @staticmethod
    def _choices(task: Task, buttons, x0: np.ndarray, enumerate_all: bool):
        """Assignments of the buttons to endpoints to try from start ``x0``."""
        if not buttons:
            return [{}]
        if enumerate_all:
            endpoints = range(len(task.plant.endpoints))
            return [dict(zip(buttons, combo)) for combo in itertools.product(endpoints, repeat=len(buttons))]
        offsets = np.cumsum([0] + [len(s) for s in task.sequences])
        y0 = task.plant.fk(x0)
        return [{(j, i): task.sequences[j].steps[i].assigned(y0[offsets[j] + i]) for j, i in buttons}]

