"""The reproduction's protocol: the paper's rule with one learning rate, fixed before any claim.

The paper states steepest descent (eq. 4) but no learning rate ``alpha``. Choosing one per study
after seeing its verdict would let the choice decide the verdict, so the reproduction fixes one
rule in advance (:data:`CALIBRATION_RULE`) and every paper study's reading runs at its result:
the largest ``alpha`` of :data:`GRID` at which a task that is itself no claim, ``line-a`` (five
buttons on a line, one sequence learned alone), is performed in recall on at least
:data:`REQUIRED` of :data:`CALIBRATION_SEEDS` seeds within :data:`CALIBRATION_TRIALS` trials,
under :data:`~methods.sequential_network.params.PAPER`. A pass through several sequences takes the
mean of their gradients (``pass_gradient = "mean"``, ours: eq. 3's sum at ``alpha / m``), so that
the calibrated ``alpha`` is the same step for one sequence and four.

:func:`protocol` gives a study's learner overrides at the calibrated rate, and refuses to change
the rule (``learning_rate``, ``momentum``, ``optimizer``, ``update``, ``pass_gradient``): a study's
reading cannot override ``alpha``. :func:`sensitivity_settings` gives the labelled variants every
finding tables beside its verdict: ``alpha / 3``, ``3 alpha`` and momentum 0.9 (off-paper) at
``alpha (1 - 0.9)``, the protocol's long-run step (momentum 0.9 at ``alpha`` itself would take
steps ten times the protocol's).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

from methods.sequential_network.params import PAPER
from workbench.interface.registry import make
from workbench.measure.metrics import evaluate
from workbench.model.standard_tasks import load_task

CALIBRATION_TASK = "line-a"
GRID = (10.0, 5.0, 3.0, 2.0, 1.0, 0.5, 0.3)
"""The learning rates tried, largest first (about two per factor of three)."""
CALIBRATION_SEEDS = 5
REQUIRED = 4
CALIBRATION_TRIALS = 1500
"""The calibration's trial cap: the learner's default, no stop on a stall."""

CALIBRATION_RULE = (
    f"alpha is the largest of {', '.join(f'{a:g}' for a in GRID)} at which {CALIBRATION_TASK} (one sequence "
    f"learned alone, no claim of the paper) is performed in recall within tolerance on at least {REQUIRED} of "
    f"{CALIBRATION_SEEDS} seeds (0-{CALIBRATION_SEEDS - 1}) in {CALIBRATION_TRIALS} trials under PAPER "
    "(steepest descent, momentum 0, one update per pass with the pass's gradient the mean over its sequences); "
    "fixed before any claim is measured, and used by every paper study"
)

RULE_KEYS = ("learning_rate", "momentum", "optimizer", "update", "pass_gradient")
"""The parameters that make the learning rule: a study's protocol run may not set them."""

MOMENTUM = 0.9
"""The off-paper variant's momentum (the learner's default)."""
SENSITIVITY_SEEDS = 5
"""Seeds of each sensitivity variant (the first of the study's seeds)."""


@dataclass(frozen=True)
class Calibration:
    """The calibration's result: ``alpha`` and, per rate tried (largest first, stopping at the
    first that passes), how many seeds performed the task."""

    alpha: float
    tried: tuple[tuple[float, int], ...]

    def record(self) -> dict:
        """What a finding stores of it: ``alpha``, the rule in words, the rates tried."""
        return {
            "alpha": self.alpha,
            "rule": CALIBRATION_RULE,
            "task": CALIBRATION_TASK,
            "tried": [{"alpha": a, "performed": k, "of": CALIBRATION_SEEDS} for a, k in self.tried],
        }


def performed(alpha: float) -> int:
    """How many of the calibration's seeds perform ``line-a`` in recall at ``alpha`` under PAPER."""
    task = load_task(CALIBRATION_TASK)
    method = make(
        "sequential-network",
        **PAPER,
        pass_gradient="mean",
        learning_rate=alpha,
        trials=CALIBRATION_TRIALS,
        patience=CALIBRATION_TRIALS,
    )
    solutions = method.solve_many(task, list(range(CALIBRATION_SEEDS)))
    return sum(evaluate(task, s).satisfied for s in solutions)


@functools.cache
def calibrate() -> Calibration:
    """:data:`CALIBRATION_RULE` applied: the grid from its largest rate down, to the first that
    passes (the largest that does). Computed once per process (a few seconds)."""
    tried = []
    for alpha in GRID:
        tried.append((alpha, performed(alpha)))
        if tried[-1][1] >= REQUIRED:
            return Calibration(alpha, tuple(tried))
    raise RuntimeError(f"no learning rate of {GRID} performs {CALIBRATION_TASK} on {REQUIRED} seeds: {tried}")


def protocol(**overrides) -> dict:
    """The learner's overrides for a study's protocol run: :data:`PAPER` at the calibrated
    ``alpha`` with the study's own settings of the simulation (its plans, trials, feedback...).
    A :class:`ValueError` if ``overrides`` sets any of :data:`RULE_KEYS`."""
    ruled = sorted(set(overrides) & set(RULE_KEYS))
    if ruled:
        raise ValueError(f"the protocol fixes {', '.join(ruled)}; a variant is a sensitivity_settings() entry")
    return dict(PAPER) | {"pass_gradient": "mean", "learning_rate": calibrate().alpha} | overrides


def sensitivity_settings(**overrides) -> dict[str, tuple[str, dict]]:
    """The variants of a study's protocol run, by their role in the sensitivity table
    (:data:`~workbench.paper.reproduction.ROLES`): the setting in words and the learner's overrides.
    The protocol at ``alpha / 3`` and ``3 alpha``, and with momentum 0.9 (off-paper: the paper
    states steepest descent) at ``alpha (1 - 0.9)``, whose long-run step on a steady gradient is
    the protocol's."""
    alpha = calibrate().alpha
    base = protocol(**overrides)
    slow = alpha * (1 - MOMENTUM)
    return {
        "alpha / 3": (f"alpha / 3 = {alpha / 3:.3g}", base | {"learning_rate": alpha / 3}),
        "3 alpha": (f"3 alpha = {3 * alpha:.3g}", base | {"learning_rate": 3 * alpha}),
        "off-paper": (
            f"momentum {MOMENTUM:g}, rate {slow:.3g} (off-paper)",
            base | {"momentum": MOMENTUM, "learning_rate": slow},
        ),
    }


def protocol_label() -> str:
    """The protocol's row label in a sensitivity table: ``alpha = 3 (the protocol)``."""
    return f"alpha = {calibrate().alpha:g} (the protocol)"
