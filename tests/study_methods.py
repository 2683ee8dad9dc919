"""Methods that misbehave on purpose, for the study-runner tests (loaded as a plugin)."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from workbench import Method, Solution, recording, register
from workbench.study import MethodSpec, Study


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
        xs = [np.clip(rng.uniform(-0.01, 0.01, (len(s), task.plant.dof)), task.plant.lower, task.plant.upper)
              for s in task.sequences]
        return Solution(x=xs, history=[clock.record(1, [np.zeros_like(x) for x in xs]), clock.record(2, xs)])


@dataclass(frozen=True)
class SlowParams:
    """Attributes:
    delay: Seconds to sleep before answering.
    """

    delay: float = 2.0


@register("test-slow")
class Slow(Center):
    """test-center, two seconds a row by default: a run slow enough to interrupt from the CLI."""

    Params = SlowParams


@register("test-raiser")
class Raiser(Method):
    """Always raises."""

    def solve(self, task, seed):
        raise RuntimeError(f"boom on {task.name} with seed {seed}")


SLOW = Study("slow", "a grid slow enough to be killed part-way", tasks=("line-a", "cyclic-square"), seeds=3,
             methods=(MethodSpec("test-center", {"delay": 0.1}), MethodSpec("pseudoinverse")))
