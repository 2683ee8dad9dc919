"""The fast paths held to the general paths they stand in for: the robots' closed-form kinematics
(batched NumPy, compiled Numba) to Pinocchio, the per-step methods' equality rows to the general
rows, the per-step methods' compiled iterations to their Python ones, and the per-step history to its
definition. (Every declared capability is also held to the plant protocol in ``test_plants.py``.)"""

from __future__ import annotations

import numpy as np
import pytest

from methods.jacobian_transpose import JacobianTranspose, JacobianTransposeParams
from methods.newton import free_step
from methods.pseudoinverse import Pseudoinverse, PseudoinverseParams
from robots.compiled import fk_jacobian, scratch
from workbench import load_task
from workbench.interface.stepwise import Performance, performances_history
from workbench.measure.history import Recording
from workbench.measure.residuals import EqualityRows, GeneralRows, step_rows
from workbench.model.constraints import TargetConstraint
from workbench.model.functions import Components
from workbench.model.plants import FunctionPlant, capabilities
from workbench.model.task import ArticulatoryConstraint, Sequence, Task

PLANTS = ("cyclic-square", "two-arm", "planar-2link-arc")  # tasks naming each Pinocchio plant


@pytest.mark.parametrize("task_name", PLANTS)
def test_batch_kinematics_equal_pinocchio(task_name):
    robot = load_task(task_name).plant
    x = np.random.default_rng(0).uniform(-1, 1, (200, robot.dof))
    np.testing.assert_allclose(robot.batch_fk(x), robot.fk(x), rtol=0, atol=1e-12)
    np.testing.assert_allclose(robot.batch_fk(x[7]), robot.fk(x[7]), rtol=0, atol=1e-12)


@pytest.mark.parametrize("task_name", PLANTS)
def test_compiled_kinematics_equal_pinocchio(task_name):
    """:func:`robots.compiled.fk_jacobian` against Pinocchio, at random postures and within 1e-3
    of the bounds (where a sine-coded unit's cos q = sqrt((1 - x)(1 + x)) replaces cos(asin x))."""
    robot = load_task(task_name).plant
    rng = np.random.default_rng(7)
    x = rng.uniform(-1, 1, (300, robot.dof))
    x[:100] = np.sign(x[:100]) * rng.uniform(0.999, 1.0, (100, robot.dof))
    x[0] = 1.0
    y, J = np.empty((len(x), robot.target_dim)), np.empty((len(x), robot.target_dim, robot.dof))
    compiled = capabilities(robot).compiled
    poses, units = scratch(compiled)
    for n in range(len(x)):
        fk_jacobian(compiled, x[n], y[n], J[n], poses, units)
    np.testing.assert_allclose(y, robot.fk(x), rtol=0, atol=1e-14)
    np.testing.assert_allclose(J[1:], robot.jacobian(x[1:]), rtol=1e-12, atol=1e-13)
    np.testing.assert_allclose(J[0], robot.jacobian(x[0]), rtol=1e-9)  # dq/dx ~ 7e5 at the bound


def one_step(robot, target) -> Task:
    return Task("one", robot, (Sequence("s", (TargetConstraint.build(target),)),))


def test_step_rows_takes_the_equality_rows_only_where_they_apply():
    robot = load_task("cyclic-square").plant
    target = robot.fk(np.zeros(robot.dof))
    task = one_step(robot, target)
    assert isinstance(step_rows(task, task.sequences[0].steps[0]), EqualityRows)
    caps = ArticulatoryConstraint(Components([0]), TargetConstraint.build([0.2], kinds=["le"]))
    others = [
        Task("one", robot, task.sequences, gain=np.diag([2.0, 1.0])),
        Task("one", robot, task.sequences, constraints=(caps,)),
        Task("one", robot, (Sequence("s", (TargetConstraint.build(target, kinds=["eq", "le"]),)),)),
        load_task("two-arm"),  # buttons
        one_step(FunctionPlant(robot.fk, robot.jacobian, robot.dof, robot.target_dim, -1, 1), target),  # no fk_jacobian
    ]
    for other in others:
        assert isinstance(step_rows(other, other.sequences[0].steps[0]), GeneralRows)


@pytest.mark.parametrize("task_name", ("cyclic-square", "two-arm"))
def test_equality_rows_equal_the_general_rows(task_name):
    robot = load_task(task_name).plant
    rng = np.random.default_rng(4)
    for x in rng.uniform(-1, 1, (20, robot.dof)):
        task = one_step(robot, robot.fk(rng.uniform(-1, 1, robot.dof)))
        step = task.sequences[0].steps[0]
        fast, general = step_rows(task, step), GeneralRows(task, step)
        assert isinstance(fast, EqualityRows)
        now, expected = fast.residual(x), general.residual(x)
        for field in ("residual", "weighted", "jacobian"):
            np.testing.assert_array_equal(getattr(now, field), getattr(expected, field))
        assert now.error == expected.error
        assert step_rows(task, step).error(x) == general.error(x)


def test_equality_rows_evaluate_a_posture_changed_in_place_afresh():
    """The cached residual is that of the posture's values: a caller that changes its array in
    place after :meth:`EqualityRows.error` gets the new posture's residual, not the old one."""
    robot = load_task("cyclic-square").plant
    target = robot.fk(np.full(robot.dof, 0.2))
    fk_jacobian = capabilities(robot).fk_jacobian
    rows = EqualityRows(fk_jacobian, target)
    x = np.zeros(robot.dof)
    rows.error(x)
    x[:] = 0.2  # in place: the same array object, another posture
    np.testing.assert_array_equal(
        rows.residual(x).residual, EqualityRows(fk_jacobian, target).residual(x.copy()).residual
    )
    assert rows.residual(x).error == pytest.approx(0.0, abs=1e-12)


COMPILED_METHODS = {
    "plain": Pseudoinverse(PseudoinverseParams()),
    "nullspace": Pseudoinverse(PseudoinverseParams(nullspace_gain=0.3)),
    "transpose": JacobianTranspose(JacobianTransposeParams(max_iterations=300)),
    "transpose-fixed": JacobianTranspose(JacobianTransposeParams(step_rule="fixed", alpha=0.3, max_iterations=300)),
}
"""The compiled loops' configurations, each against its Python path (the fixed step on
Manipulator I only: on the two-armed plant 0.3 meets no target within 300 iterations). The
transpose's Armijo cases are marked slow: its Python iterations take 5-20 s."""


@pytest.mark.parametrize(
    "task_name, method",
    [
        pytest.param(task, method, id=f"{name}-{task}", marks=pytest.mark.slow if name == "transpose" else ())
        for name, method in COMPILED_METHODS.items()
        for task in ("cyclic-square", "two-arm")
        if (name, task) != ("transpose-fixed", "two-arm")
    ],
)
def test_compiled_single_step_equals_the_general_path(task_name, method, monkeypatch):
    """Reachable targets, targets at the edge of the workspace (units near their bounds) and
    unreachable ones beyond it, from random starts: the compiled iterations (the pseudoinverse's
    :mod:`methods.newton`, the Jacobian transpose's :func:`methods.jacobian_transpose.descend_step`)
    and the Python ones on the general rows (Pinocchio's kinematics) solve the same targets, in
    the same number of iterations, with every iterate equal to 1e-9.

    They differ by rounding only (the closed-form kinematics and Pinocchio's agree to 1e-15), but
    at a clamped local minimum, where an unsolved target's iterations end, a rounding difference
    flips a unit's clamping and the paths part: the unsolved targets are held to staying unsolved.
    """
    robot = load_task(task_name).plant
    rng = np.random.default_rng(5)
    n = 20 if isinstance(method, Pseudoinverse) else 8  # the transpose's Python iterations are many, and slow
    edge = robot.fk(np.sign(rng.uniform(-1, 1, (n, robot.dof))) * rng.uniform(0.9, 1, (n, robot.dof)))
    targets = np.vstack([robot.fk(rng.uniform(-1, 1, (n, robot.dof))), edge, 1.2 * edge])
    starts = rng.uniform(-1, 1, targets.shape[:1] + (robot.dof,))
    params = method.params
    tasks = [one_step(robot, target) for target in targets]
    fast = [method.solve_step(task, task.sequences[0].steps[0], x0) for task, x0 in zip(tasks, starts)]
    monkeypatch.setattr(f"{type(method).__module__}.step_rows", GeneralRows)
    solved = clamped = 0
    for task, target, x0, fast_path in zip(tasks, targets, starts, fast):
        general_path = np.stack(method.solve_step(task, task.sequences[0].steps[0], x0))
        ok = [np.linalg.norm(target - robot.fk(path[-1])) <= params.tolerance for path in (fast_path, general_path)]
        assert ok[0] == ok[1]
        if ok[0]:
            assert len(fast_path) == len(general_path)
            np.testing.assert_allclose(fast_path, general_path, rtol=0, atol=1e-9)
            solved += 1
        assert np.all(np.abs(fast_path) <= 1.0)
        clamped += np.any(np.abs(fast_path) == 1.0)
    assert solved >= n // 2 and clamped >= n // 2  # reachable targets were solved, and the bounds were active


@pytest.mark.parametrize("task_name", ("cyclic-square", "cyclic-square-cw", "two-arm"))
def test_stepwise_history_equals_its_definition(task_name):
    """Record k holds every step's k-th posture (its last if it stopped earlier), stamped with
    each step's time split evenly over its iterations."""
    task = load_task(task_name)
    solution = Pseudoinverse(PseudoinverseParams(start="random")).solve(task, 1)
    rng = np.random.default_rng(6)
    paths = [
        [np.vstack([np.clip(row + rng.normal(0, 0.01, (rng.integers(0, 4), row.size)), -1, 1), row]) for row in xs]
        for xs in solution.x
    ]  # per step made-up iterates, then its posture
    durations = [[float(rng.uniform(0.1, 1)) for _ in steps] for steps in paths]
    performances = [
        Performance(np.concatenate(steps), np.array([len(path) for path in steps]), np.array(times))
        for steps, times in zip(paths, durations)
    ]
    history = performances_history(performances, Recording())
    assert [record.iteration for record in history] == list(range(1, len(history) + 1))
    for k, record in enumerate(history, start=1):
        for xs, steps in zip(record.x, paths):
            np.testing.assert_array_equal(xs, np.stack([path[min(k, len(path)) - 1] for path in steps]))
        expected = sum(
            t * min(k, len(p)) / len(p) for steps, times in zip(paths, durations) for p, t in zip(steps, times)
        )
        assert record.seconds == pytest.approx(expected, rel=1e-12)
    np.testing.assert_array_equal(np.vstack(history[-1].x), np.vstack(solution.x))
    assert [r.iteration for r in performances_history(performances, Recording(every=2))] == [
        k for k in range(1, len(history) + 1) if k % 2 == 0 or k == len(history)
    ]


@pytest.mark.parametrize("damping", [0.0, 0.05])
@pytest.mark.parametrize("m", [2, 4])
def test_compiled_step_equals_numpy_pinv(m, damping):
    """:func:`methods.newton.free_step` (one-sided Jacobi) against ``numpy.linalg.pinv`` (or
    the damped solve) for m-row Jacobians: well-conditioned, ill-conditioned (condition 1e3 to
    1e8) and rank-deficient ones, with clamped columns and a null-space pull."""
    rng = np.random.default_rng(9)
    checked = 0
    for condition in (1.0, 1e3, 1e6, 1e8, np.inf):
        for _ in range(40):
            J = rng.normal(size=(m, 6))
            if condition > 1:  # the second row nearly (or exactly) a multiple of the first
                J[1] = 0.7 * J[0] + (
                    0.0 if np.isinf(condition) else rng.normal(size=6) * np.linalg.norm(J[0]) / condition
                )
            free = rng.uniform(size=6) > 0.25
            e, pull = rng.normal(size=m), rng.normal(size=6)
            Jf = J * free
            if damping == 0:
                inverse = np.linalg.pinv(Jf, rcond=1e-10)
            else:
                inverse = Jf.T @ np.linalg.inv(Jf @ Jf.T + damping**2 * np.eye(m))
            for use_pull in (False, True):
                expected = inverse @ e + (pull * free - inverse @ (Jf @ (pull * free)) if use_pull else 0.0)
                out = np.empty(6)
                free_step(J, e, pull, use_pull, free, damping, np.empty((m, 6)), np.empty((m, m)), np.empty(m), out)
                scale = np.linalg.norm(expected) * (1e2 if np.isinf(condition) else max(condition, 1e2))
                np.testing.assert_allclose(out, expected, rtol=0, atol=1e-13 * max(scale, 1.0))
                assert np.all(out[~free] == 0.0)
                checked += 1
    assert checked == 400
