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

Decision variables. For a plant that declares an articulation (a Pinocchio robot; see
:class:`workbench.plants.Capabilities`) they are the joint coordinates ``q`` of every step, with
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

History (``unit = "iteration"``). Every iterate of every solve (every start and, enumerated, every
button assignment from it) is recorded as a trajectory in articulatory units, then the result.
CasADi's ``iteration_callback`` hands over each iterate's decision variables: one callback lives
on each cached :class:`Problem` and is pointed at the current solve's :class:`IterateLog` for the
duration of each solver call. For robots the variables are joint coordinates, mapped to ``x`` by
``x_of_z`` as the solution is. IPOPT's initial point (the start, not an iterate) is not recorded;
the iterate after a solve's ``k``-th iteration is numbered ``k`` plus the iterations of the solves
before it, with ``start`` the index of the solve from 0 (start by start, assignments within a
start; ``info["iterations_per_solve"]`` has their counts). With ``record_every``
(:mod:`workbench.history`) an iterate is kept when its number is a multiple of it, and in any case
when it is the last of its solve. The last record (``kind = "result"``, numbered with the total of
iterations, ``start`` the solve chosen) holds the returned trajectory itself, so that its
evaluated error is the row's ``max_error``. Records are clipped to the articulatory bounds as the
solution is: IPOPT's bound relaxation lets an iterate out by about 1e-8 (relative), and clipped,
every record is a trajectory the plant accepts, moved by no more than that. Recording costs
about 25 us per iteration (half of it CasADi calling into Python, half taking the iterate):
12-16% of ``wall_s`` on cyclic-square, four-squares and two-arm (45 -> 52 ms, 165 -> 185 ms,
0.75 -> 0.86 s), within the noise on circles of 256 and 4096 steps, where a record of 4096 steps
is 196 KB (390 records, 77 MB, at ``record_every = 1``; 16, 3 MB, at 50).

Setup. :meth:`Trajopt.setup` imports CasADi and builds the NLP of the task's shape into the cache
with the options :meth:`Trajopt.solve` uses, so that the build counts in ``setup_s``, not
``wall_s``.
"""

from __future__ import annotations

import functools
import hashlib
import itertools
import time
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from workbench.constraints import ButtonConstraint
from workbench.history import HistoryRecord, Recording, recording
from workbench.method import Method, Solution, replayed
from workbench.plants import Plant, capabilities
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


def _in_joint_space(plant: Plant) -> bool:
    """Whether the NLP's variables are joint coordinates: for plants that declare an articulation
    (with its joint-space CasADi function, as Pinocchio robots do); otherwise they are ``x``."""
    return capabilities(plant).articulation is not None


class IterateLog:
    """Where the iterates of one solve go: history records of the current ``solve``.

    The solver reports its initial point and then the iterate after each iteration;
    :meth:`see` skips the initial point (the start, not an iterate) and numbers the iterate
    after the solve's ``k``-th iteration ``first + k``, so that numbers run on across solves.
    It keeps the decision variables of the iterates ``clock`` wants, and holds the most recent
    other one in case it is the solve's last; :meth:`close`, after the solve, turns them into
    records, so that an iterate the stride leaves out is never converted.

    Args:
        records: The history to append to.
        clock: The recording of the current ``solve`` (its clock and stride).
        trajectories: ``R`` iterates' decision variables ``(R, dof * N)`` -> per sequence their
            articulatory vectors ``(R, n_steps, dof)`` (:meth:`Problem.trajectories`).
        first: Iterations of the ``solve``'s earlier solves; this solve's first iterate is
            ``first + 1``.
        start: Which solve of the ``solve`` this is (start and button assignment), from 0.
    """

    def __init__(
        self,
        records: list[HistoryRecord],
        clock: Recording,
        trajectories: Callable[[np.ndarray], list[np.ndarray]],
        first: int,
        start: int,
    ) -> None:
        self.records, self.clock, self.trajectories = records, clock, trajectories
        self.first, self.start = first, start
        self.iterations = -1  # the first report is the initial point, iteration 0
        self.kept: list[tuple[int, np.ndarray, float]] = []  # iteration, z, seconds
        self.held: tuple[int, np.ndarray, float] | None = None  # the latest iterate not kept
        self.error: Exception | None = None  # raised while taking an iterate

    def see(self, z: np.ndarray) -> None:
        """Take the solver's current iterate ``z`` (decision variables, owned by the log)."""
        self.iterations += 1
        if self.iterations == 0:
            return
        iteration = self.first + self.iterations
        if self.clock.wants(iteration):
            self.kept.append((iteration, z, self.clock.seconds()))
            self.held = None
        else:
            self.held = (iteration, z, self.clock.seconds())

    def close(self) -> int:
        """Append the records of the kept iterates and of the last one; the solve's iterations."""
        seen = self.kept + ([self.held] if self.held else [])
        if seen:
            blocks = self.trajectories(np.stack([z for _, z, _ in seen]))
            self.records.extend(
                HistoryRecord(iteration, tuple(block[r] for block in blocks), seconds, "iterate", self.start)
                for r, (iteration, _, seconds) in enumerate(seen)
            )
        self.kept, self.held = [], None
        return max(self.iterations, 0)


@functools.cache
def _iteration_callback() -> type:
    """The ``casadi.Callback`` that hands each iterate to an :class:`IterateLog` (defined on first
    use, so that importing this module does not import CasADi)."""
    import casadi as ca

    class IterationCallback(ca.Callback):
        """An ``nlpsol`` ``iteration_callback``: its inputs are the solver's outputs at the
        current iterate (``x``, ``f``, ``g``, ``lam_x``, ``lam_g``, ``lam_p``); it passes a copy
        of ``x`` to ``log`` (when one is attached) and returns 0, to continue.

        It reads CasADi's buffers (``eval_buffer``) rather than DMs (``eval``), which cost two to
        three times as much per iterate. An exception in ``log`` would make CasADi stop the solver
        with a warning, changing the result: it is kept in ``log.error`` instead, for
        :meth:`Problem.solve` to raise once the solver returns."""

        def __init__(self, sparsity: dict[str, Any]) -> None:
            ca.Callback.__init__(self)
            self.sparsity = sparsity
            self.log: IterateLog | None = None
            self.construct("trajopt_iterates", {})

        def get_n_in(self) -> int:
            return ca.nlpsol_n_out()

        def get_n_out(self) -> int:
            return 1

        def get_name_in(self, i: int) -> str:
            return ca.nlpsol_out(i)

        def get_name_out(self, i: int) -> str:
            return "continue"

        def get_sparsity_in(self, i: int) -> ca.Sparsity:
            return self.sparsity[ca.nlpsol_out(i)]

        def has_eval_buffer(self) -> bool:
            return True

        def eval_buffer(self, arg: tuple[memoryview, ...], res: tuple[memoryview, ...]) -> int:
            if self.log is not None and self.log.error is None:
                try:
                    self.log.see(np.frombuffer(arg[0], dtype=np.float64).copy())
                except Exception as error:  # raised by Problem.solve once the solver returns
                    self.log.error = error
            np.frombuffer(res[0], dtype=np.float64)[:] = 0.0
            return 0

    return IterationCallback


class Problem:
    """The NLP of one task shape, built once: decision variables, objective, constraint rows.

    Attributes:
        solver: The CasADi ``nlpsol`` function, with :attr:`callback` as its
            ``iteration_callback``.
        callback: Hands each iterate to the :class:`IterateLog` attached by :meth:`solve`
            (none otherwise: the solver may be called directly, as the benchmarks do).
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
            declared = capabilities(plant)
            x_of_z = ca.Function("x", [z], [declared.articulation.casadi_to_articulatory(z)])
            y_of_z = declared.casadi_joint_fk()
            lower, upper = declared.articulation.joint_limits(plant.lower, plant.upper)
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
            block = D[:, first : first + count]
            steps = block[:, 1:] - block[:, :-1]  # (dof, count - 1): d_i - d_{i-1}
            if sequence.cyclic and count > 1:
                steps = ca.horzcat(steps, block[:, 0] - block[:, -1])
            objective += 0.5 * ca.sum1(ca.sum2(steps * ca.mtimes(W, steps)))
            if spec.posture_weight > 0:
                offsets = X[:, first : first + count] - ca.repmat(ca.DM(spec.posture), 1, count)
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
        # a task of single steps and no criteria has an objective with no terms: a structural
        # zero, which nlpsol refuses ("Expected a dense 'f'"); densified it is the number 0
        nlp = {"x": ca.vec(Z), "f": ca.densify(ca.SX(objective)), "g": ca.vertcat(*rows)}
        self.nlp = nlp  # the symbolic problem, for benchmarks against other solvers
        self.objective = ca.Function("objective", [nlp["x"]], [objective])
        n_z, n_g = nlp["x"].numel(), nlp["g"].numel()
        self.callback = _iteration_callback()(
            {  # the solver's sparsity_out, which the solver checks
                "x": ca.Sparsity.dense(n_z, 1),
                "f": ca.Sparsity.scalar(),
                "g": ca.Sparsity.dense(n_g, 1),
                "lam_x": ca.Sparsity.dense(n_z, 1),
                "lam_g": ca.Sparsity.dense(n_g, 1),
                "lam_p": ca.Sparsity(0, 0),
            }
        )
        self.solver = ca.nlpsol(
            "trajopt", solver, nlp, {**QUIET.get(solver, {}), **options, "iteration_callback": self.callback}
        )
        self.x_of_z = x_of_z.map(total)
        self._x_buffer, self._x_eval = self.x_of_z.buffer()  # x_of_z on numpy memory (trajectories)
        self.to_z = plant.to_joint if _in_joint_space(plant) else (lambda x: np.asarray(x))
        self.lbz = np.tile(lower, total)
        self.ubz = np.tile(upper, total)
        self.dof, self.counts, self.lower, self.upper = dof, counts, plant.lower, plant.upper
        self.build_s = time.perf_counter() - start

    def trajectories(self, z: np.ndarray) -> list[np.ndarray]:
        """Decision variables ``z``, one solution ``(dof * N,)`` or ``R`` of them ``(R, dof * N)``,
        as trajectories: per sequence the articulatory vectors of its steps in each,
        ``(R, n_steps, dof)``, clipped to the articulatory bounds (IPOPT may relax a bound by
        round-off).

        ``x_of_z`` is evaluated on CasADi's function buffer, without DMs: 0.6 ms a trajectory of
        4096 steps against 2.9 ms through ``x_of_z(...)`` (3 us against 30 us on cyclic-square),
        with the same values to the bit. The arrays are laid out as ``x_of_z(...)``'s values
        always were, column-major: the objective of the result row (an ``einsum``) depends on
        the layout in its last bit."""
        z = np.ascontiguousarray(z, dtype=float).reshape(-1, self.lbz.shape[0])  # rows of vec(Z), Z (dof, N)
        x = np.empty((z.shape[0], self.dof, sum(self.counts)))  # per row X (dof, N), row-major
        column = np.empty(z.shape[1])  # X column-major, as CasADi writes it
        self._x_buffer.set_res(0, memoryview(column))
        for z_r, x_r in zip(z, x):
            self._x_buffer.set_arg(0, memoryview(z_r))
            self._x_eval()
            x_r[...] = column.reshape(-1, self.dof).T
        np.clip(x, self.lower[:, None], self.upper[:, None], out=x)
        steps = x.transpose(0, 2, 1)  # (R, N, dof)
        ends = np.cumsum(self.counts)
        return [steps[:, end - count : end] for count, end in zip(self.counts, ends)]

    def solve(self, log: IterateLog, x0: np.ndarray, lbg: np.ndarray, ubg: np.ndarray) -> dict[str, Any]:
        """One solver call from ``x0`` (articulatory, ``(N, dof)``) with row bounds ``lbg, ubg``,
        its iterates going to ``log``; the solver's outputs (``x``, ``f``, ``g``, ...)."""
        self.callback.log = log
        try:
            result = self.solver(x0=self.to_z(x0).ravel(), lbx=self.lbz, ubx=self.ubz, lbg=lbg, ubg=ubg)
        finally:
            self.callback.log = None
        if log.error is not None:
            raise log.error
        return result


_problems: OrderedDict[str, Problem] = OrderedDict()


def _signature(task: Task, solver: str, options: dict[str, Any]) -> str:
    """A key for the NLP's shape: everything that changes it except the targets (bounds)."""
    plant = task.plant
    fk = capabilities(plant).casadi_joint_fk() if _in_joint_space(plant) else plant.casadi_fk()
    spec = task.smoothness
    parts: list[Any] = [
        type(plant).__name__,
        plant.dof,
        plant.target_dim,
        plant.lower,
        plant.upper,
        fk.serialize(),
        [(len(s), s.cyclic) for s in task.sequences],
        spec.matrix(plant.dof),
        spec.domain,
        spec.posture,
        spec.posture_weight,
        [(type(h.function).__name__, vars(h.function)) for h in task.constraints],
        [(type(c.function).__name__, vars(c.function), c.target, c.gain.initial) for c in task.criteria],
        solver,
        sorted(options.items()),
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


def _random_trajectory(
    rng: np.random.Generator, lower: np.ndarray, upper: np.ndarray, counts: list[int], start: str = "corner"
) -> np.ndarray:
    """Postures for sequences of ``counts`` steps from ``rng``: for each sequence one corner of
    the box at every step (``corner``), or every step uniform over the box (``uniform``)."""
    lo, hi = _box(lower, upper)
    if start == "corner":
        return np.vstack(
            [np.repeat(np.where(rng.random(lo.shape[0]) < 0.5, lo, hi)[None, :], count, axis=0) for count in counts]
        )
    return rng.uniform(lo, hi, (sum(counts), lower.shape[0]))


def _button_steps(task: Task) -> list[tuple[int, int]]:
    return [
        (j, i)
        for j, s in enumerate(task.sequences)
        for i, step in enumerate(s.steps)
        if isinstance(step, ButtonConstraint)
    ]


@register("trajopt")
class Trajopt(Method):
    """CasADi/IPOPT trajectory optimisation of eq. (12): the smoothest trajectory that meets
    every constraint."""

    Params = TrajoptParams
    unit = "iteration"

    def _options(self) -> dict[str, Any]:
        """The ``nlpsol`` options: ``options`` over, for IPOPT, ``tolerance`` and ``mu_strategy``."""
        p = self.params
        if p.solver == "ipopt":
            return {"ipopt.tol": p.tolerance, "ipopt.mu_strategy": p.mu_strategy, **p.options}
        return p.options

    def setup(self, task: Task) -> None:
        """Import CasADi and build (or find cached) the NLP of ``task``'s shape with the solver and
        options :meth:`solve` uses, so that the build counts in ``setup_s``. A solver name or
        option CasADi refuses is left for :meth:`solve` to report as a failed solution."""
        try:
            problem(task, self.params.solver, self._options())
        except RuntimeError:
            return

    def repeat(self, task: Task, solutions: list[Solution], cycles: int) -> list[list[np.ndarray | None]]:
        """A plan, replayed: every performance is the first (:func:`replayed`)."""
        return replayed(task, solutions)

    def solve(self, task: Task, seed: int, initial: list[np.ndarray] | None = None) -> Solution:
        """Solve ``task`` from ``starts`` random trajectories (and ``initial``, if given); the
        history holds every iterate of every solve and then the result (module docstring)."""
        clock = recording()
        p = self.params
        try:
            built = problem(task, p.solver, self._options())
        except RuntimeError as error:  # CasADi refuses the solver name or an option
            return Solution(x=[], status="failed", message=f"{p.solver}: {_first_line(error)}")
        rng = np.random.default_rng(seed)
        plant = task.plant
        counts = [len(s) for s in task.sequences]
        starts = [_random_trajectory(rng, plant.lower, plant.upper, counts, p.start) for _ in range(p.starts)]
        if initial is not None:
            starts.append(np.clip(np.vstack([np.asarray(x, dtype=float) for x in initial]), plant.lower, plant.upper))
        buttons = _button_steps(task)
        enumerate_all = p.assignment == "enumerate" and len(plant.endpoints) ** len(buttons) <= p.max_assignments
        runs = []
        history: list[HistoryRecord] = []
        iterations = 0  # of every solve so far
        solve_s = 0.0
        for x0 in starts:
            for choice in self._choices(task, buttons, x0, enumerate_all):
                lbg, ubg = _row_bounds(task, choice)
                log = IterateLog(history, clock, built.trajectories, iterations, len(runs))
                begin = time.perf_counter()
                try:
                    result = built.solve(log, x0, lbg, ubg)
                except RuntimeError as error:  # the solver crashed (e.g. a NaN in an evaluation)
                    log.close()
                    return Solution(x=[], history=history, status="failed", message=f"{p.solver}: {_first_line(error)}")
                solve_s += time.perf_counter() - begin
                iterations += log.close()
                g = np.asarray(result["g"]).ravel()
                violation = float(np.max(np.maximum(lbg - g, g - ubg), initial=0.0))
                runs.append((violation, float(result["f"]), result, built.solver.stats()))
        feasible = [k for k, r in enumerate(runs) if r[0] <= p.feasibility_tolerance]
        chosen = (
            min(feasible, key=lambda k: runs[k][1]) if feasible else min(range(len(runs)), key=lambda k: runs[k][0])
        )
        violation, _, best, stats = runs[chosen]
        xs = [block[0] for block in built.trajectories(best["x"])]
        history.append(clock.record(iterations, xs, "result", chosen))
        message = (
            ""
            if feasible
            else (
                f"{p.solver}: {stats.get('return_status', 'unknown')}; no start met the constraints "
                f"(least violation {violation:.3g})"
            )
        )
        return Solution(
            x=xs,
            history=history,
            message=message,
            info={
                "build_s": built.build_s,
                "solve_s": solve_s,
                "solves": len(runs),
                "feasible_solves": len(feasible),
                "objective": float(built.objective(built.to_z(np.vstack(xs)).ravel())),  # the NLP's f at x
                "return_status": stats.get("return_status", ""),
                "solver_iterations": stats.get("iter_count"),
                "iterations_per_solve": [r[3].get("iter_count") for r in runs],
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
