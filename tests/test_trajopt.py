"""trajopt: the reference optimum of eq. (12), checked against known optima and the metrics."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

import methods.trajopt as trajopt
import robots
from methods.trajopt import IterateLog, _random_trajectory, problem
from workbench import available, load_task, make, run
from workbench.measure.metrics import temporal_cost
from workbench.model.constraints import TargetConstraint
from workbench.model.functions import Components, SquaredDistance
from workbench.model.plants import LinearPlant
from workbench.model.task import (
    ArticulatoryConstraint,
    Criterion,
    GainSchedule,
    Sequence,
    Smoothness,
    Task,
)
from workbench.testing import solved


def test_toy_linear_gives_the_papers_answer():
    result = run(make("trajopt"), load_task("toy-linear"), seed=0)
    np.testing.assert_allclose(result.solution.x[0], [[1.0, 0.6, 0.0], [1.0, 0.4, 0.0]], atol=1e-6)
    assert result.metrics.smoothness == pytest.approx(0.02, abs=1e-7)  # IPOPT relaxes rows by 1e-8


def test_equality_constrained_quadratic_matches_its_kkt_solution():
    """min 1/2 sum |x_i - x_{i-1}|^2 + gamma sum |x_i|^2  s.t.  C x_i = b_i: a linear KKT system
    (the posture term makes the optimum unique: without it x_i + v, C v = 0, is as good)."""
    rng = np.random.default_rng(0)
    C = rng.normal(size=(2, 4))
    b = rng.normal(size=(3, 2))
    gamma = 0.1
    task = Task(
        "kkt",
        LinearPlant(C),
        (Sequence("s", tuple(TargetConstraint.build(t) for t in b)),),
        smoothness=Smoothness(posture=np.zeros(4), posture_weight=gamma),
    )
    n, d, k = 3, 4, 2
    D = np.zeros((n - 1, n))
    D[np.arange(n - 1), np.arange(n - 1)], D[np.arange(n - 1), np.arange(1, n)] = -1, 1
    H = np.kron(D.T @ D, np.eye(d)) + 2 * gamma * np.eye(n * d)  # Hessian of the objective
    A = np.kron(np.eye(n), C)
    kkt = np.block([[H, A.T], [A, np.zeros((n * k, n * k))]])
    expected = np.linalg.solve(kkt, np.concatenate([np.zeros(n * d), b.ravel()]))[: n * d]
    result = run(make("trajopt", starts=2), task, seed=0)
    np.testing.assert_allclose(result.solution.x[0].ravel(), expected, atol=1e-7)


def weighted_square() -> Task:
    """cyclic-square with every term of the temporal constraint switched on."""
    base = load_task("cyclic-square")
    smooth = Smoothness(
        weight=np.array([2.0, 1.0, 0.5, 0.5, 1.5, 1.0]),
        mask=np.array([1, 1, 1, 0, 1, 1]),
        domain="joint",
        posture=np.full(6, 0.1),
        posture_weight=0.05,
    )
    criterion = Criterion(SquaredDistance(np.zeros(6)), 0.0, GainSchedule(0.02, "linear", 10))
    limit = ArticulatoryConstraint(Components([2]), TargetConstraint.build([-0.5], kinds=["ge"]))
    return Task("weighted", base.plant, base.sequences, smoothness=smooth, criteria=(criterion,), constraints=(limit,))


@pytest.mark.parametrize("name", ["cyclic-square", "two-arm", "toy-linear", "weighted"])
def test_the_nlp_objective_is_the_workbench_functional(name):
    task = weighted_square() if name == "weighted" else load_task(name)
    result = run(make("trajopt", starts=2), task, seed=1)
    assert result.metrics.status == "satisfied", result.metrics
    assert result.solution.info["objective"] == pytest.approx(result.metrics.objective, abs=1e-9)
    assert result.metrics.objective == pytest.approx(temporal_cost(task, result.solution.x), abs=1e-12)
    if name == "weighted":
        assert np.all(result.solution.x[0][:, 2] >= -0.5 - 1e-9)  # the hard constraint on x holds


def test_best_of_twenty_starts_is_at_least_as_smooth_as_every_other_method():
    best = run(make("trajopt", starts=20), load_task("cyclic-square"), seed=0).metrics
    assert best.status == "satisfied"
    for name in (n for n in available() if not n.startswith("test-")):  # no test doubles
        other = solved(name, "cyclic-square").metrics
        if name != "trajopt" and other.status == "satisfied":
            assert best.smoothness <= other.smoothness + 1e-9, (name, other.smoothness)


def test_more_starts_never_do_worse():
    task = load_task("four-squares")
    few = run(make("trajopt", starts=1), task, seed=0).metrics.smoothness
    many = run(make("trajopt", starts=6), task, seed=0).metrics.smoothness
    assert many <= few + 1e-9


def test_inequalities_and_ranges_bind_only_when_needed():
    base = load_task("line-a")
    loose = [
        TargetConstraint.build([0.3, np.nan], kinds=["ge", "free"]),
        TargetConstraint.build([np.nan, np.nan], kinds=["range", "range"], lower=[0.1, -0.1], upper=[0.2, 0.1]),
    ]
    task = Task("ineq", base.plant, (Sequence("s", tuple(loose)),))
    result = run(make("trajopt", starts=3), task, seed=0)
    assert result.metrics.status == "satisfied"
    # both regions can be met by one posture only if it lies in both: x >= 0.3 and x <= 0.2 cannot,
    # so the optimum sits on the boundaries x = 0.3 and x = 0.2 (the smallest possible move)
    y = task.plant.fk(result.solution.x[0])
    assert y[0, 0] == pytest.approx(0.3, abs=1e-6) and y[1, 0] == pytest.approx(0.2, abs=1e-6)


def test_one_built_problem_serves_other_targets():
    a, b = load_task("cyclic-square"), load_task("shifted-square")
    assert problem(a, "ipopt", {"ipopt.tol": 1e-13}) is problem(b, "ipopt", {"ipopt.tol": 1e-13})
    assert problem(a) is not problem(load_task("line-a"))


def test_enumerating_assignments_is_no_worse_than_keeping_the_initial_ones():
    task = load_task("two-arm")
    enumerated = run(make("trajopt", starts=2), task, seed=0)
    initial = run(make("trajopt", starts=2, assignment="initial"), task, seed=0)
    assert enumerated.solution.info["solves"] == 2 * 16 and initial.solution.info["solves"] == 2
    assert enumerated.metrics.status == "satisfied"
    assert enumerated.metrics.smoothness <= initial.metrics.smoothness + 1e-9


def test_a_given_initial_trajectory_is_one_more_start():
    task = load_task("line-b")
    guess = run(make("pseudoinverse"), task, seed=0)
    method = make("trajopt", starts=1)
    result = method.solve(task, 0, initial=guess.solution.x)
    assert result.info["solves"] == 2
    assert temporal_cost(task, result.x) <= guess.metrics.objective


def test_an_unreachable_target_is_an_honest_not_satisfied():
    base = load_task("cyclic-square")
    far = Sequence("far", (TargetConstraint.build([2.0, 0.0]), TargetConstraint.build([0.5, 0.0])))
    result = run(make("trajopt", starts=2), Task("far", base.plant, (far,)), seed=0)
    assert result.metrics.status == "not_satisfied"
    assert "ipopt:" in result.metrics.message and "no start met the constraints" in result.metrics.message
    assert result.metrics.max_error > 0.5


@pytest.mark.parametrize(
    "params, words",
    [(dict(solver="no-such-solver"), "no-such-solver"), (dict(options={"ipopt.no_such_option": 1}), "ipopt")],
)
def test_solver_errors_become_failed_rows(params, words):
    result = run(make("trajopt", **params), load_task("line-a"), seed=0)
    assert result.metrics.status == "failed" and words in result.metrics.message


def test_other_casadi_solvers_are_selectable():
    """CasADi's SQP method with its active-set QP solver, on the convex toy problem: it lands on the
    exact vertex of the paper's answer (IPOPT, an interior-point method, only approaches it)."""
    quiet_qp = {"print_iter": False, "print_header": False, "print_info": False}
    options = {
        "qpsol": "qrqp",
        "qpsol_options": quiet_qp,
        "print_time": False,
        "print_iteration": False,
        "print_header": False,
        "print_status": False,
    }
    result = run(make("trajopt", solver="sqpmethod", starts=2, options=options), load_task("toy-linear"), seed=0)
    assert result.metrics.status == "satisfied", result.metrics
    np.testing.assert_allclose(result.solution.x[0], [[1.0, 0.6, 0.0], [1.0, 0.4, 0.0]], atol=1e-9)
    # the iteration callback is nlpsol's, so the SQP iterates are the history too
    assert len(result.history) == sum(result.solution.info["iterations_per_solve"]) + 1
    assert result.history.error[-1] == result.metrics.max_error


def test_corner_starts_hold_one_corner_of_the_box_and_follow_the_seed():
    plant = load_task("cyclic-square").plant
    first = _random_trajectory(np.random.default_rng(3), plant.lower, plant.upper, [5, 5])
    again = _random_trajectory(np.random.default_rng(3), plant.lower, plant.upper, [5, 5])
    np.testing.assert_array_equal(first, again)
    for block in (first[:5], first[5:]):  # each sequence holds its own corner
        assert np.all(block == block[0]) and np.all((block[0] == plant.lower) | (block[0] == plant.upper))
    uniform = _random_trajectory(np.random.default_rng(3), plant.lower, plant.upper, [5], "uniform")
    assert np.all((uniform >= plant.lower) & (uniform <= plant.upper)) and not np.all(uniform == uniform[0])


@pytest.mark.parametrize("start", ["corner", "uniform"])
def test_the_same_seed_gives_the_same_solution(start):
    task = load_task("cyclic-square")
    a, b = (run(make("trajopt", starts=3, start=start), task, seed=4) for _ in range(2))
    np.testing.assert_array_equal(a.solution.x[0], b.solution.x[0])
    assert a.metrics.status == "satisfied"


def test_both_barrier_strategies_reach_the_same_optimum_of_a_convex_task():
    """toy-linear has one optimum: IPOPT's monotone barrier rule (its default) and the adaptive
    one (trajopt's default) must agree on it to 1e-9 in the objective."""
    task = load_task("toy-linear")
    monotone = run(make("trajopt", starts=2, mu_strategy="monotone"), task, seed=0)
    adaptive = run(make("trajopt", starts=2), task, seed=0)
    assert adaptive.solution.info["objective"] == pytest.approx(monotone.solution.info["objective"], abs=1e-9)
    np.testing.assert_allclose(adaptive.solution.x[0], monotone.solution.x[0], atol=1e-6)


# -- the history: every iterate of every solve, then the result -------------------------------------


@pytest.mark.parametrize("name, starts, solves", [("cyclic-square", 3, 3), ("two-arm", 1, 16)])
def test_the_history_is_every_iterate_of_every_solve_then_the_result(name, starts, solves):
    """Each IPOPT iteration of each solve (start x button assignment: two-arm enumerates 16) is
    one record, numbered on across solves; the last record is the returned trajectory."""
    result = run(make("trajopt", starts=starts), load_task(name), seed=0)
    history, info = result.history, result.solution.info
    per_solve = info["iterations_per_solve"]
    total = sum(per_solve)
    assert len(history) == total + 1 and history.kind == ("iterate",) * total + ("result",)
    np.testing.assert_array_equal(history.iteration[:-1], np.arange(1, total + 1))
    assert history.iteration[-1] == total == result.metrics.iterations
    assert info["solves"] == solves and set(history.start) == set(range(solves))
    np.testing.assert_array_equal(history.start[:-1], np.repeat(np.arange(len(per_solve)), per_solve))
    assert np.all(np.diff(history.seconds) >= 0)
    last = result.solution.history[-1]
    for recorded, returned in zip(last.x, result.solution.x):
        np.testing.assert_array_equal(recorded, returned)
    assert history.error[-1] == result.row()["max_error"]
    assert history.objective[-1] == result.row()["objective"]
    assert history.smoothness[-1] == result.row()["smoothness"]


def test_the_result_is_the_last_iterate_of_the_best_feasible_solve():
    result = run(make("trajopt", starts=4), load_task("cyclic-square"), seed=2)
    history, records = result.history, result.solution.history
    starts = history.start[:-1]
    last = np.flatnonzero(np.append(starts[1:] != starts[:-1], True))  # each solve's last iterate
    chosen = last[starts[last] == records[-1].start][0]
    np.testing.assert_array_equal(records[chosen].x[0], records[-1].x[0])  # IPOPT returns its last iterate
    met = last[history.error[last] <= 1e-6]  # the solves that met the constraints
    assert history.objective[-1] == pytest.approx(history.objective[met].min(), abs=1e-12)


def test_the_best_feasible_objective_so_far_never_increases():
    result = run(make("trajopt", starts=4), load_task("four-squares"), seed=0)
    best = result.history.best_objective
    found = ~np.isnan(best)
    assert found.any() and np.all(found[np.argmax(found) :])  # once found, a best stays
    assert np.all(np.diff(best[found]) <= 0)
    assert best[-1] == pytest.approx(result.metrics.objective)


def test_records_are_clipped_to_the_articulatory_bounds_as_the_result_is(monkeypatch):
    """On toy-linear (x is the decision variable) IPOPT's relaxed bounds let iterates out of
    [0, 1]^3 by about 1e-8; the records are clipped back."""
    seen, see = [], IterateLog.see

    def spy(self, z):
        seen.append(z.copy())
        see(self, z)

    monkeypatch.setattr(IterateLog, "see", spy)
    task = load_task("toy-linear")
    result = run(make("trajopt", starts=2), task, seed=0)
    iterates = np.reshape(seen, (-1, 3))
    assert np.any((iterates < task.plant.lower) | (iterates > task.plant.upper))
    for record in result.solution.history:
        assert np.all((record.x[0] >= task.plant.lower) & (record.x[0] <= task.plant.upper))


def test_record_every_keeps_fewer_records_but_each_solves_last_and_the_result():
    task, method = load_task("cyclic-square"), make("trajopt", starts=3)
    full, sparse = run(method, task, 0), run(method, task, 0, record_every=7)
    ends = set(np.cumsum(full.solution.info["iterations_per_solve"]))
    total = full.history.iteration[-1]
    assert len(sparse.history) < len(full.history)
    assert set(sparse.history.iteration[:-1]) == set(range(7, total + 1, 7)) | ends
    assert sparse.history.kind[-1] == "result" and sparse.history.iteration[-1] == total
    assert set(sparse.history.start) == {0, 1, 2}
    assert sparse.row()["max_error"] == full.row()["max_error"] == sparse.history.error[-1]
    np.testing.assert_array_equal(sparse.solution.x[0], full.solution.x[0])
    kept = {record.iteration: record for record in full.solution.history[:-1]}
    for record in sparse.solution.history[:-1]:  # the same iterates as the full history's
        np.testing.assert_array_equal(record.x[0], kept[record.iteration].x[0])


def test_the_callback_takes_the_solvers_outputs():
    built = problem(load_task("two-arm"), "ipopt", make("trajopt")._options())
    for i in range(ca.nlpsol_n_out()):
        assert built.callback.name_in(i) == ca.nlpsol_out(i)
        assert built.callback.sparsity_in(i) == built.solver.sparsity_out(i)
    assert built.callback.log is None  # detached after every solve


def test_an_error_while_recording_fails_the_row_rather_than_stopping_the_solver(monkeypatch):
    def broken(self, z):
        raise ValueError("no room for the iterate")

    monkeypatch.setattr(IterateLog, "see", broken)
    result = run(make("trajopt", starts=1), load_task("line-a"), seed=0)
    assert result.metrics.status == "failed" and "no room for the iterate" in result.metrics.message
    assert problem(load_task("line-a"), "ipopt", make("trajopt")._options()).callback.log is None


def test_setup_builds_the_nlp_that_solve_then_finds_in_the_cache(monkeypatch):
    builds = []
    build = trajopt.Problem.__init__

    def counted(self, *args, **kwargs):
        builds.append(args[0].name)
        build(self, *args, **kwargs)

    cached_at_solve, solve = [], trajopt.Trajopt.solve

    def solve_after_setup(self, task, seed, initial=None):
        cached_at_solve.append(trajopt._signature(task, "ipopt", self._options()) in trajopt._problems)
        return solve(self, task, seed, initial)

    monkeypatch.setattr(trajopt.Problem, "__init__", counted)
    monkeypatch.setattr(trajopt.Trajopt, "solve", solve_after_setup)
    base = load_task("cyclic-square")
    shapes = [
        Task(f"setup-{n}", base.plant, (Sequence("s", base.sequences[0].steps[:n], cyclic=True),)) for n in (3, 2)
    ]  # shapes no other test builds
    method = make("trajopt", starts=1)
    method.setup(shapes[0])
    assert builds == ["setup-3"]
    assert trajopt._signature(shapes[0], "ipopt", method._options()) in trajopt._problems
    method.solve(shapes[0], 0)
    run(method, shapes[0], 0)
    assert builds == ["setup-3"]  # neither solve nor the run's setup built again
    run(method, shapes[1], 0)
    assert builds == ["setup-3", "setup-2"] and cached_at_solve == [True] * 3  # the run's one build: its setup's


def test_setup_leaves_a_refused_solver_for_solve_to_report():
    task, method = load_task("line-a"), make("trajopt", solver="no-such-solver")
    method.setup(task)  # does not raise
    solution = method.solve(task, 0)
    assert solution.status == "failed" and solution.message.startswith("no-such-solver: ")


def test_a_task_of_one_step_has_an_objective_of_no_terms_and_is_solved():
    """One step per sequence and no criteria: nothing to minimise, only the constraint to meet
    (the objective was a structural zero, which IPOPT's interface refused)."""
    task = Task("one", robots.load("panda"), (Sequence("s", (TargetConstraint.build([0.5, 0.1, 0.4]),)),))
    result = run(make("trajopt"), task, 0)
    assert result.metrics.status == "satisfied", result.metrics.message
    assert result.metrics.objective == 0.0


def two_sequences_with_a_posture() -> Task:
    """A linear plant, two sequences (one cyclic, one not, one of a single step) and the posture
    term: every kind of block the derivatives are assembled from."""
    plant = LinearPlant(np.array([[1.0, 0.5, 0.0], [0.0, 1.0, -0.5]]))
    targets = [TargetConstraint.build(t) for t in ([0.1, 0.2], [0.3, 0.1], [0.2, -0.1])]
    return Task(
        "two-sequences",
        plant,
        (Sequence("a", tuple(targets), cyclic=True), Sequence("b", tuple(targets[:2])), Sequence("c", (targets[0],))),
        smoothness=Smoothness(weight=np.array([1.0, 2.0, 0.5]), posture=np.full(3, 0.2), posture_weight=0.1),
    )


@pytest.mark.parametrize("name", ["weighted", "two-arm", "panda-circle", "two-sequences"])
def test_the_derivatives_from_one_steps_are_casadis_of_the_whole_nlp(name):
    """IPOPT's Jacobian of the rows and Hessian of the Lagrangian, assembled from one step's and one
    transition's blocks (``_constraint_jacobian``, ``_lagrangian_hessian``), against CasADi's
    derivatives of the whole NLP: the same sparsity, the Jacobian to the bit, the Hessian to
    round-off (its sums are taken in another order)."""
    tasks = {"weighted": weighted_square, "two-sequences": two_sequences_with_a_posture}
    task = tasks[name]() if name in tasks else load_task(name)
    built = problem(task, "ipopt", make("trajopt")._options())
    z, f, g = built.nlp["x"], built.nlp["f"], built.nlp["g"]
    lam_f, lam_g = ca.SX.sym("lam_f"), ca.SX.sym("lam_g", g.numel())
    jacobian = ca.Function("jacobian", [z], [g, ca.jacobian(g, z)])
    hessian = ca.Function("hessian", [z, lam_f, lam_g], [ca.triu(ca.hessian(lam_f * f + ca.dot(lam_g, g), z)[0])])
    jac_g, hess_lag = built.solver.get_function("nlp_jac_g"), built.solver.get_function("nlp_hess_l")
    assert jac_g.sparsity_out(1) == jacobian.sparsity_out(1)
    assert hess_lag.sparsity_out(0) == hessian.sparsity_out(0)
    rng = np.random.default_rng(0)
    for _ in range(3):
        zv, sigma, lam = rng.uniform(-1.5, 1.5, z.numel()), rng.uniform(0.5, 2), rng.normal(size=g.numel())
        for ours, theirs in zip(jac_g(zv, []), jacobian(zv)):
            np.testing.assert_array_equal(ours.full(), theirs.full())
        expected = hessian(zv, sigma, lam).full()
        np.testing.assert_allclose(
            hess_lag(zv, [], sigma, lam).full(), expected, rtol=0, atol=1e-14 * np.abs(expected).max()
        )
