"""The per-step methods' rows as recorded before the ``StepwiseMethod`` base class (issue 29, item 3),
and the script that records them.

``python tests/stepwise_baseline.py`` (re)writes ``tests/data/stepwise_baseline.json``: for each
case (a method, a parameter set) and each task of :data:`TASKS`, per seed of :data:`SEEDS`, the
recalled postures (JSON floats, which round-trip exactly), the history's length, iterations and
last record's postures, a SHA-256 of every record's postures and of the repeated performances
(``drift``'s input), the iterations and the metrics. ``test_stepwise_baseline`` holds the methods
to it bit for bit (timing aside), so that moving them onto the base changes no result. Re-record
only when a change of the results is intended, and say so in the commit.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np

from workbench import load_task, make, robot_task_names, standard_task_names
from workbench.measure.metrics import REPEATS, judge

FILE = Path(__file__).parent / "data" / "stepwise_baseline.json"
SEEDS = (0, 1)
TASKS = standard_task_names() + robot_task_names()
"""Every standard task and every robot task."""
SLOW = {"jacobian-transpose-defaults": {"panda-circle"}, "jacobian-transpose-fixed": {"panda-circle"}}
"""Per case, the tasks left out: over 40 s each (``panda-circle``'s 7 joints take Jacobian
transpose hundreds of iterations per step)."""
CASES: dict[str, tuple[str, dict]] = {
    "pseudoinverse-defaults": ("pseudoinverse", {}),
    "pseudoinverse-damped": ("pseudoinverse", dict(damping=0.05, nullspace_gain=0.1, start="random")),
    "jacobian-transpose-defaults": ("jacobian-transpose", {}),
    "jacobian-transpose-fixed": ("jacobian-transpose", dict(step_rule="fixed", alpha=0.5, max_iterations=300)),
}
"""Name -> (method, parameter overrides): each method's defaults and one other parameter set."""
METRICS = ("status", "max_error", "rms_error", "smoothness", "max_step", "drift", "objective", "iterations")


def _digest(arrays) -> str:
    """SHA-256 of the arrays' float64 bytes in order (``None`` as a marker)."""
    h = hashlib.sha256()
    for a in arrays:
        h.update(b"none" if a is None else np.ascontiguousarray(a, dtype=np.float64).tobytes())
    return h.hexdigest()


def tasks(case: str) -> list[str]:
    """The tasks a case is recorded on: :data:`TASKS` but its :data:`SLOW` ones."""
    return [task for task in TASKS if task not in SLOW.get(case, ())]


def measure(method_name: str, overrides: dict, task_name: str) -> list[dict]:
    """Per seed, the row's recall, history and figures, solved as a study does (setup, solve,
    repeat for drift, judge)."""
    task = load_task(task_name)
    method = make(method_name, **overrides)
    method.setup(task)
    rows = []
    for seed in SEEDS:
        solution = method.solve(task, seed)
        repeated = method.repeat(task, [solution], REPEATS)[0]
        metrics, _ = judge(task, solution, 1, repeated)
        last = solution.history[-1]
        row = dict(
            x=[np.asarray(x).tolist() for x in solution.x],
            history_length=len(solution.history),
            history_iterations=[r.iteration for r in solution.history],
            history_last_x=[np.asarray(x).tolist() for x in last.x],
            history_digest=_digest(x for r in solution.history for x in r.x),
            repeated_digest=_digest(repeated),
            status=solution.status,
        )
        row.update({name: getattr(metrics, name) for name in METRICS})
        rows.append(row)
    return rows


if __name__ == "__main__":
    recorded = {name: {task: measure(*case, task) for task in tasks(name)} for name, case in CASES.items()}
    FILE.write_text(json.dumps(recorded, indent=1) + "\n")
    print(f"wrote {FILE}")
