"""Methods that misbehave on purpose, for the study-runner tests (loaded as a plugin)."""

from __future__ import annotations

import os
import time
from dataclasses import dataclass

import numpy as np

from workbench import KnownFailure, Method, Solution, recording, register
from workbench.running.study import MethodSpec, Study


@dataclass(frozen=True)
class DelayParams:
    """Attributes:
    delay: Seconds to sleep before answering.
    """

    delay: float = 0.0


@register("test-center")
class Center(Method):
    """Every step at the centre of the bounds plus a seeded jitter, after a delay."""

    Params = DelayParams

    def solve(self, task, seed):
        clock = recording()
        time.sleep(self.params.delay)
        rng = np.random.default_rng(seed)
        xs = [
            np.clip(rng.uniform(-0.01, 0.01, (len(s), task.plant.dof)), task.plant.lower, task.plant.upper)
            for s in task.sequences
        ]
        return Solution(x=xs, history=[clock.record(1, [np.zeros_like(x) for x in xs]), clock.record(2, xs)])


@dataclass(frozen=True)
class SlowParams(DelayParams):
    """Attributes:
    delay: Seconds to sleep before answering (2 by default).
    """

    delay: float = 2.0


@register("test-slow")
class Slow(Center):
    """test-center, two seconds a row by default: a run slow enough to interrupt from the CLI."""

    Params = SlowParams


@register("test-declared")
class Declared(Center):
    """test-center, declaring a known failure on toy-linear for one delay alone."""

    known_failures = {"toy-linear": KnownFailure("declared for a delay of 1 ms", "failed", when={"delay": 0.001})}


@register("test-control")
class Control(Center):
    """test-center, declared a control (it satisfies almost nothing, on purpose)."""

    control = "a test double that answers the centre of the bounds"


@register("test-raiser")
class Raiser(Method):
    """Always raises."""

    def solve(self, task, seed):
        raise RuntimeError(f"boom on {task.name} with seed {seed}")


@register("test-not-a-solution")
class NotASolution(Method):
    """Returns a dict instead of a Solution: a breach of the method contract."""

    def solve(self, task, seed):
        return {"x": [np.zeros((len(s), task.plant.dof)) for s in task.sequences]}


@register("test-wrong-shape")
class WrongShape(Method):
    """Returns one posture per sequence of the wrong width: a breach of the method contract."""

    def solve(self, task, seed):
        return Solution(x=[np.zeros((len(s), task.plant.dof + 1)) for s in task.sequences])


@register("test-out-of-bounds")
class OutOfBounds(Method):
    """Returns postures 50 units above the bounds (where the arms' asin-coded units cannot even be
    evaluated): a breach of the method contract."""

    def solve(self, task, seed):
        return Solution(x=[np.full((len(s), task.plant.dof), 50.0) for s in task.sequences])


@register("test-no-x")
class NoX(Method):
    """Returns a Solution whose x is None: a breach of the method contract."""

    def solve(self, task, seed):
        return Solution(x=None)


@register("test-chatty")
class Chatty(Method):
    """Prints to standard output from Python and straight to file descriptor 1 (as a C solver
    does), then returns the centre of the bounds."""

    def solve(self, task, seed):
        print("chatty: print() to sys.stdout")
        os.write(1, b"chatty: write to file descriptor 1\n")
        xs = [np.zeros((len(s), task.plant.dof)) for s in task.sequences]
        return Solution(x=xs, history=[recording().record(1, xs)])


SLOW = Study(
    "slow",
    "a grid slow enough to be killed part-way",
    tasks=("line-a", "cyclic-square"),
    seeds=3,
    methods=(MethodSpec("test-center", {"delay": 0.1}), MethodSpec("pseudoinverse")),
)
