"""The sequential-network learner's rows as recorded before issue 27, and the script that records them.

Re-recorded once for issue 28, whose protocol changed the paper's rows: a pass through several
sequences takes the mean of their gradients (``pass_gradient = "mean"``, the default), and the
reproduction runs PAPER at the calibrated learning rate :data:`PROTOCOL_ALPHA` (it was 1, the
learner's default). The ``paper-*`` cases changed; the others were left as recorded before.

``python tests/learner_baseline.py`` (re)writes ``tests/data/learner_baseline.json``: for each
case (a task, a parameter set, seeds) every seed's recalled postures (JSON floats, which
round-trip exactly), ``max_error``, ``smoothness`` and trials. ``test_learner_baseline``
holds the learner to it, so that options added beyond the paper leave the paper's rows unchanged.
Re-record only when a change of the protocol is intended, and say so in the commit.
"""

from __future__ import annotations

import json
from pathlib import Path

from methods.sequential_network.params import PAPER
from workbench import load_task, make
from workbench.measure.metrics import evaluate

FILE = Path(__file__).parent / "data" / "learner_baseline.json"
ROBOT = dict(
    model_hidden_units=16, model_trials=500, model_batch=20, model_rate=1.0, optimizer="adam", learning_rate=0.01
)
PROTOCOL_ALPHA = 3.0
"""The reproduction's calibrated learning rate (``studies._protocol.calibrate``) when recorded."""
CASES: dict[str, tuple[str, dict, int]] = {
    "paper-cyclic-square": ("cyclic-square", dict(PAPER, learning_rate=PROTOCOL_ALPHA, trials=300), 3),
    "paper-four-squares": ("four-squares", dict(PAPER, learning_rate=PROTOCOL_ALPHA, trials=200), 2),
    "defaults-two-arm": ("two-arm", dict(trials=200), 2),
    "defaults-line-a": ("line-a", dict(trials=150), 2),
    "robot-pick-place": ("panda-pick-place", dict(ROBOT, trials=100), 2),
}
"""Name -> (task, parameter overrides, seeds 0..n-1): the paper's preset, the defaults, and
settings like compare-robots' at reduced size (a step path with a don't-care)."""


def measure(task_name: str, overrides: dict, seeds: int) -> list[dict]:
    """Per seed, the row's recall and figures, learned batched as a study does."""
    task = load_task(task_name)
    solutions = make("sequential-network", **overrides).solve_many(task, list(range(seeds)))
    rows = []
    for solution in solutions:
        metrics = evaluate(task, solution)
        rows.append(
            dict(
                x=[x.tolist() for x in solution.x],
                max_error=metrics.max_error,
                smoothness=metrics.smoothness,
                trials=solution.info["trials"],
            )
        )
    return rows


if __name__ == "__main__":
    recorded = {name: measure(*case) for name, case in CASES.items()}
    FILE.write_text(json.dumps(recorded, indent=1) + "\n")
    print(f"wrote {FILE}")
