"""Trajectory optimisation of eq. (12) with CasADi and IPOPT: the reference optimum.

The sequential imitation problem as one nonlinear program over every step of every sequence:

    minimise    sum_j [ 1/2 sum_i (d_i - d_{i-1})^T Lambda G (d_i - d_{i-1})   (closing step if cyclic)
                        + gamma sum_i |x_i - x0|^2 + sum_criteria 1/2 g0 sum_i (k(x_i) - k*)^2 ]
    subject to  lo_i <= c(x_i) <= hi_i        every step's configurational constraint
                lo   <= k(x_i) <= hi          the task's hard constraints on x
                lower <= x_i <= upper         the articulatory bounds

The objective is :func:`workbench.measure.metrics.temporal_cost`, term by term, so the returned trajectory
is scored by the same functional it minimised. Each constraint kind enters through the bounds of
one row per component: ``eq`` as ``lo = hi = y*``, ``le``/``ge``/``range`` as one-sided or
two-sided bounds, ``free`` as ``(-inf, inf)`` (IPOPT drops it). Because the targets live only in
those bounds, one built NLP serves every target, seed and start of the same task shape.

Decision variables. For a plant that declares an articulation (a Pinocchio robot; see
:class:`workbench.model.plants.Capabilities`) they are the joint coordinates ``q`` of every step, with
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
(:mod:`workbench.measure.history`) an iterate is kept when its number is a multiple of it, and in any case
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
``wall_s``. The build is linear in the number of steps with a small constant: for IPOPT the
Jacobian of the rows and the Hessian of the Lagrangian are derived once for one step and one
transition and mapped over the steps (:func:`_constraint_jacobian`, :func:`_lagrangian_hessian`),
where CasADi's derivatives of the whole NLP swept its whole expression graph once per colour:
0.11 s of CPU at n = 256 and 1.7 s at n = 4096 against 0.26 and 4.5 s before
(``benchmarks/README.md``).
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

from workbench.interface.method import Method, replayed
from workbench.measure.history import HistoryRecord, Recording, recording
from workbench.measure.solution import Solution
from workbench.model.constraints import ButtonConstraint
from workbench.model.plants import Plant, capabilities
from workbench.model.task import Task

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


def _smoothness_term(W: Any, changes: Any) -> Any:
    """``1/2 sum_i (d_i - d_{i-1})^T Lambda G (d_i - d_{i-1})`` over the columns of ``changes``
    (``(dof, k)``: one ``d_i - d_{i-1}`` each), ``W = Lambda G``: the objective's term, and the
    transition's block of its Hessian."""
    import casadi as ca

    return 0.5 * ca.sum1(ca.sum2(changes * ca.mtimes(W, changes)))


def _posture_term(spec: Any, X: Any) -> Any:
    """``gamma sum_i |x_i - x0|^2`` over the columns of ``X`` (``(dof, k)``): the objective's
    term, and part of a step's block of its Hessian."""
    import casadi as ca

    return spec.posture_weight * ca.sumsqr(X - ca.repmat(ca.DM(spec.posture), 1, X.shape[1]))


def _transitions(task: Task) -> tuple[np.ndarray, np.ndarray]:
    """The steps ``i - 1`` and ``i`` that each term ``d_i - d_{i-1}`` of the smoothness sum joins,
    as two index arrays into the steps of every sequence in order; a cyclic sequence's closing
    term joins its last step to its first."""
    before, after, first = [], [], 0
    for sequence in task.sequences:
        count = len(sequence)
        before.append(np.arange(first, first + count - 1))
        after.append(np.arange(first + 1, first + count))
        if sequence.cyclic and count > 1:
            before.append(np.array([first + count - 1]))
            after.append(np.array([first]))
        first += count
    return np.concatenate(before), np.concatenate(after)


def _scattered(shape: tuple[int, int], rows: np.ndarray, cols: np.ndarray, values: Any) -> Any:
    """The sparse SX matrix of ``shape`` whose entry ``(r, c)`` is the sum of the ``values[k]``
    with ``rows[k] = r`` and ``cols[k] = c`` (in the order of ``k``), and structurally zero where
    there are none."""
    import casadi as ca

    n_rows, n_cols = shape
    entries, entry = np.unique(cols * n_rows + rows, return_inverse=True)  # column-major, as CasADi's
    adds = ca.DM.triplet(entry.tolist(), np.arange(rows.size).tolist(), ca.DM.ones(rows.size), entries.size, rows.size)
    sparsity = ca.Sparsity.triplet(n_rows, n_cols, (entries % n_rows).tolist(), (entries // n_rows).tolist())
    return ca.SX(sparsity, ca.mtimes(adds, values))


def _blocks(
    block: Any,
    steps: np.ndarray,
    rows_of: Callable[[np.ndarray, np.ndarray], np.ndarray],
    cols_of: Callable[[np.ndarray, np.ndarray], np.ndarray],
) -> tuple[np.ndarray, np.ndarray]:
    """Where the entries of a block go in the whole matrix, for the blocks of ``steps.size``
    steps (or transitions) mapped side by side: the rows and columns of every nonzero of the
    mapped result ``(m, n * steps.size)``, in its order. ``rows_of(r, steps)`` and
    ``cols_of(c, steps)`` place the block's row ``r`` and column ``c`` of each step."""
    r, c = (np.array(v, dtype=int) for v in block.sparsity().get_triplet())
    return rows_of(r[None, :], steps[:, None]).ravel(), cols_of(c[None, :], steps[:, None]).ravel()


def _constraint_jacobian(Z: Any, y_of_z: Any, hard_of_z: list[Any]) -> Any:
    """IPOPT's ``jac_g``: the rows ``g`` and their Jacobian in ``z = vec(Z)``, assembled from one
    step's Jacobian.

    Every row is one step's: ``c(x_i)`` (rows ``n_y i ...``) or a hard constraint's ``k(x_i)``
    (rows ``offset + n_k i ...``), so the Jacobian is ``N`` blocks, the Jacobian of one step's
    rows in its ``z_i``, derived once and mapped over the steps. CasADi derives the same block
    when it differentiates the whole of ``g`` (one sweep of the whole expression graph per
    colour of the Jacobian's columns), and the entries are the same to the bit. The rows ``g``
    are computed again beside their Jacobian, ``vec(c(x_i))`` and then each hard constraint's
    ``vec(k(x_i))`` as in the NLP, so that the two share their subexpressions.

    Args:
        Z: The decision variables, ``(dof, N)``.
        y_of_z: One step's ``c(x)`` in its ``z``.
        hard_of_z: One step's ``k(x)`` in its ``z``, per hard constraint.
    """
    import casadi as ca

    dof, total = Z.shape
    z = ca.SX.sym("z", dof)
    groups = [y_of_z] + hard_of_z
    sizes = np.array([f.size1_out(0) for f in groups])
    rows_of_z = ca.vertcat(*[f(z) for f in groups])
    block = ca.jacobian(rows_of_z, z)
    group = np.repeat(np.arange(sizes.size), sizes)  # of each row of the block
    first = np.concatenate([[0], np.cumsum(sizes * total)])[group]  # the group's first row in g
    within = np.arange(sizes.sum()) - np.concatenate([[0], np.cumsum(sizes)])[group]  # row in the group
    rows, cols = _blocks(
        block,
        np.arange(total),
        lambda r, i: first[r] + sizes[group[r]] * i + within[r],
        lambda c, i: dof * i + c,
    )
    step_rows, values = ca.Function("jac_step", [z], [rows_of_z, block]).map(total)(Z)
    ends = np.cumsum(np.concatenate([[0], sizes]))
    g = ca.vertcat(*[ca.vec(step_rows[int(a) : int(b), :]) for a, b in zip(ends, ends[1:])])
    jacobian = _scattered((g.numel(), dof * total), rows, cols, values.nz[:])
    return ca.Function("nlp_jac_g", [ca.vec(Z), ca.SX.sym("p", 0, 1)], [g, jacobian], ["x", "p"], ["g", "jac_g_x"])


def _lagrangian_hessian(
    task: Task, Z: Any, x_of_z: Any, d_of_z: Any, y_of_z: Any, criteria: Any, hard_of_z: list[Any]
) -> Any:
    """IPOPT's ``hess_lag``: the upper triangle of the Hessian of the Lagrangian
    ``sigma f(z) + lambda^T g(z)`` in ``z = vec(Z)``, assembled from blocks of one step and of
    one transition.

    Every term of the NLP touches one step or two neighbouring ones: ``f`` is a sum of per-step
    terms ``p(x_i) = gamma |x_i - x0|^2 + sum 1/2 g0 (k(x_i) - k*)^2`` and transition terms
    ``s(d_{i-1}, d_i) = 1/2 (d_i - d_{i-1})^T Lambda G (d_i - d_{i-1})``, and every row of ``g``
    is one step's ``c(x_i)`` or ``k(x_i)``. So the Hessian is the sum of ``N`` blocks
    ``dof x dof``, the Hessians of ``sigma p(x_i) + lambda_i^T c(x_i) + mu_i^T k(x_i)``
    (``lambda_i``, ``mu_i`` step i's multipliers), and of one block ``2 dof x 2 dof`` per
    transition, the Hessian of ``sigma s``. Each block is derived once, for one step and one
    transition, and mapped over the steps and transitions; their entries are summed into the
    upper triangle. CasADi's own Hessian of the whole Lagrangian (forward over reverse, one sweep
    of the whole expression graph per colour of a star colouring) was two thirds of the build.
    This one has its sparsity and its values up to the order of floating-point operations:
    within a few units in the last place (``tests/test_trajopt.py`` compares them).

    Args:
        task: The task (its sequences, smoothness and criteria).
        Z: The decision variables, ``(dof, N)``.
        x_of_z, d_of_z, y_of_z: One step's articulatory vector ``x``, smoothness domain ``d``
            and plant output ``c(x)`` in its ``z``.
        criteria: One step's criterion terms ``1/2 g0 (k(x) - k*)^2`` in its ``x``, a column.
        hard_of_z: One step's ``k(x)`` in its ``z``, per hard constraint.
    """
    import casadi as ca

    dof, total = Z.shape
    spec = task.smoothness
    sizes = [f.size1_out(0) for f in [y_of_z] + hard_of_z]

    # -- one step's block: the Hessian of sigma p(x) + lambda^T c(x) + mu^T k(x) in z --------
    z, sigma = ca.SX.sym("z", dof), ca.SX.sym("sigma")
    multipliers = [ca.SX.sym(f"lambda{k}", size) for k, size in enumerate(sizes)]
    x = x_of_z(z)
    p = ca.sum1(criteria(x))
    if spec.posture_weight > 0:
        p += _posture_term(spec, x)
    rows = sum((ca.dot(m, f(z)) for m, f in zip(multipliers, [y_of_z] + hard_of_z)), ca.SX(0))
    step = ca.hessian(sigma * p + rows, z)[0]

    # -- one transition's block: the Hessian of sigma s(d(z_a), d(z_b)) in (z_a, z_b) --------
    za, zb = ca.SX.sym("za", dof), ca.SX.sym("zb", dof)
    change = d_of_z(zb) - d_of_z(za)
    transition = ca.hessian(sigma * _smoothness_term(ca.DM(spec.matrix(dof)), change), ca.vertcat(za, zb))[0]

    # -- every step's and transition's block, at its multipliers; summed into the triangle ---
    lam_f, lam_g = ca.SX.sym("lam_f"), ca.SX.sym("lam_g", total * sum(sizes))
    ends = np.cumsum([0] + [size * total for size in sizes])
    per_step = [ca.reshape(lam_g[int(a) : int(b)], size, total) for a, b, size in zip(ends, ends[1:], sizes)]
    steps = ca.Function("hess_step", [z, sigma, *multipliers], [step]).map(total)(Z, lam_f, *per_step)
    rows, cols = _blocks(step, np.arange(total), lambda r, i: dof * i + r, lambda c, i: dof * i + c)
    values = [steps.nz[:]]
    before, after = _transitions(task)
    if before.size:
        ends_of = np.stack([before, after], axis=1)  # (E, 2): the steps of z_a and z_b
        pairs = ca.Function("hess_transition", [za, zb, sigma], [transition]).map(before.size)
        values.append(pairs(Z[:, before.tolist()], Z[:, after.tolist()], lam_f).nz[:])
        t_rows, t_cols = _blocks(
            transition,
            np.arange(before.size),
            lambda r, e: dof * ends_of[e, r // dof] + r % dof,
            lambda c, e: dof * ends_of[e, c // dof] + c % dof,
        )
        rows, cols = np.concatenate([rows, t_rows]), np.concatenate([cols, t_cols])
    upper = rows <= cols
    values = ca.vertcat(*values)[np.flatnonzero(upper).tolist()]
    hessian = _scattered((dof * total, dof * total), rows[upper], cols[upper], values)
    return ca.Function(
        "nlp_hess_l",
        [ca.vec(Z), ca.SX.sym("p", 0, 1), lam_f, lam_g],
        [hessian],
        ["x", "p", "lam_f", "lam_g"],
        ["triu_hess_gamma_x_x"],
    )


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

        # -- one step's terms: the criteria's 1/2 g0 (k(x) - k*)^2 and the hard constraints' k(x) -
        xs = ca.SX.sym("x", dof)
        criteria = ca.Function(
            "criteria",
            [xs],
            [ca.vertcat(*[c.gain.initial * 0.5 * ca.sumsqr(c.function.casadi(xs) - c.target) for c in task.criteria])],
        )
        hard = [ca.Function("k", [xs], [h.function.casadi(xs)]) for h in task.constraints]
        hard_of_z = [ca.Function("k", [z], [k(x_of_z(z))]) for k in hard]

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
            objective += _smoothness_term(W, steps)
            if spec.posture_weight > 0:
                objective += _posture_term(spec, X[:, first : first + count])
            if task.criteria:  # added step by step, criterion by criterion
                objective = ca.sum1(ca.vertcat(objective, ca.vec(criteria.map(count)(X[:, first : first + count]))))
            first += count

        # -- constraint rows: c(x_i) per step, then the hard constraints' k(x_i) ---------------
        rows = [ca.vec(Y)] + [ca.vec(k.map(total)(X)) for k in hard]
        # a task of single steps and no criteria has an objective with no terms: a structural
        # zero, which nlpsol refuses ("Expected a dense 'f'"); densified it is the number 0
        nlp = {"x": ca.vec(Z), "f": ca.densify(ca.SX(objective)), "g": ca.vertcat(*rows)}
        self.nlp = nlp  # the symbolic problem, for benchmarks against other solvers
        self.objective = ca.Function("objective", [nlp["x"]], [objective])
        n_z, n_g = nlp["x"].numel(), nlp["g"].numel()
        if solver == "ipopt":
            # IPOPT's derivatives from one step's and one transition's, rather than CasADi's of
            # the whole NLP; and no "nlp_grad" (the Lagrangian's gradient, which nlpsol uses only
            # for multipliers it computes itself: lam_p, none here, and calc_* options off)
            derived = {"jac_g": _constraint_jacobian(Z, y_of_z, hard_of_z), "no_nlp_grad": True}
            if options.get("ipopt.hessian_approximation", "exact") == "exact":
                derived["hess_lag"] = _lagrangian_hessian(task, Z, x_of_z, d_of_z, y_of_z, criteria, hard_of_z)
            options = {**derived, **options}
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
