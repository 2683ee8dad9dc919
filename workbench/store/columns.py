"""The result columns: what one row of a study holds, in its fixed order (docs/methods.md,
"Result columns").

The store keeps rows of these columns; the runner (:mod:`workbench.running.runner`) fills one per
cell. They are defined here, on the store's floor, so that the store reads and writes rows without
importing the code that computes them.
"""

from __future__ import annotations

RESULT_COLUMNS: tuple[str, ...] = (
    "study",
    "task",
    "method",
    "label",
    "param_hash",
    "seed",
    "status",
    "satisfied",
    "max_error",
    "rms_error",
    "smoothness",
    "smoothness_joint",
    "max_step",
    "path_length_joint",
    "drift",
    "objective",
    "iterations",
    "unit",
    "iterations_to_tol",
    "seconds_to_tol",
    "wall_s",
    "setup_s",
    "repeat_s",
    "shared_by",
    "known_failure",
    "message",
    "info",
    "params",
    "task_hash",
    "method_version",
    "code",
)


IDENTITY_COLUMNS: tuple[str, ...] = ("task_hash", "method_version", "code")
"""The result columns that say what computed a row (:mod:`workbench.store.inputs`): the hash of its
task's content and its method's ``version``, which a resume checks (a row of another task content
or method version is not resumed), and the package version and git commit of the code, which it
does not (a commit changes with every edit): provenance for the summary."""

TIME_COLUMNS: tuple[str, ...] = ("wall_s", "setup_s", "repeat_s", "seconds_to_tol", "shared_by", "info")
"""The result columns that are measured times, how many rows share them (a seed learned in a
batch or alone), and the method's ``info``, which may hold times of its own (``trajopt``'s
``build_s`` and ``solve_s``): all others are the same for the same seed, wherever and however it
ran."""
