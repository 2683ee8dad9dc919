"""The per-step methods' compiled path: which steps take it, and a sequence of them in one call.

A step whose rows are :class:`workbench.measure.residuals.EqualityRows` (every component ``eq``,
identity ``Gamma``, no hard constraints), of a task with no optimality criteria, on a plant that
declares compiled kinematics (:class:`robots.compiled.Kinematics`, as the paper's planar arms
do), is iterated by a Numba kernel with no Python in the loop: the pseudoinverse's Newton
iterations (:mod:`methods.newton`) and the Jacobian transpose's descent
(:mod:`methods.jacobian_transpose`). A sequence whose every step takes it is performed in one
compiled call, so a study's sequence of 256 steps crosses from Python into compiled code once,
not 256 times; the cycles of ``repeat`` reuse what the sequence needs (its kinematics and
targets), found once. The kernels compile once per machine (Numba's cache), one process at a
time (:func:`one_process_at_a_time`).
"""

from __future__ import annotations

import fcntl
import os
import tempfile
import time
import zlib
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from robots.compiled import Kinematics
from workbench.interface.stepwise import Performance, SequenceSolver
from workbench.measure.residuals import EqualityRows, StepRows, step_rows
from workbench.model.plants import capabilities
from workbench.model.task import Sequence, Task

SequenceLoop = Callable[[Kinematics, np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]
"""A compiled sequence: ``(kinematics, targets (n, target_dim), start (dof,)) -> (visited,
counts)``, as :attr:`workbench.interface.stepwise.Performance.visited` and ``counts``."""


def compiled_kinematics(task: Task, rows: StepRows) -> Kinematics | None:
    """The plant's compiled kinematics where a step with ``rows`` takes the compiled path (its
    rows are :class:`EqualityRows`, the task has no optimality criteria, the plant declares
    compiled kinematics), else ``None``: the one place that picks the path."""
    compiled = capabilities(task.plant).compiled
    return compiled if isinstance(rows, EqualityRows) and not task.criteria else None


def compiled_performer(task: Task, step_by_step: SequenceSolver, loop: SequenceLoop) -> SequenceSolver:
    """The performance of a sequence whose every step takes the compiled path by ``loop`` (in one
    call, its seconds split over the steps by their iterations), of any other by
    ``step_by_step``. What a sequence's loop needs is found at its first performance."""
    prepared: dict[Sequence, tuple[Kinematics, np.ndarray] | None] = {}  # a sequence -> its loop's inputs

    def prepare(sequence: Sequence) -> tuple[Kinematics, np.ndarray] | None:
        rows = [step_rows(task, step) for step in sequence.steps]
        compiled = compiled_kinematics(task, rows[0])
        if compiled is None or not all(isinstance(r, EqualityRows) for r in rows):
            return None
        return compiled, rows[0].target[None] if len(rows) == 1 else np.stack([r.target for r in rows])

    def perform(task: Task, sequence: Sequence, x: np.ndarray) -> Performance:
        if sequence not in prepared:
            prepared[sequence] = prepare(sequence)
        if prepared[sequence] is None:
            return step_by_step(task, sequence, x)
        compiled, targets = prepared[sequence]
        begin = time.perf_counter()
        visited, counts = loop(compiled, targets, x)
        return Performance(visited, counts, (time.perf_counter() - begin) / len(visited) * counts)

    return perform


COMPILE_LOCK = (
    Path(tempfile.gettempdir())
    / f"edof-workbench-numba-{zlib.crc32(str(Path(__file__).resolve().parent).encode()):08x}.lock"
)
"""The file whose lock one process of the machine holds while it compiles a kernel of this
checkout: one per folder of these modules (Numba caches beside them), so that a second checkout
or clone, compiling its own cache, does not keep this one's processes waiting."""


@contextmanager
def one_process_at_a_time() -> Iterator[None]:
    """Hold the checkout's compilation lock (an advisory ``fcntl`` lock on :data:`COMPILE_LOCK`,
    as the results store's) for the block; other processes that want it wait. Where the lock file
    cannot be opened (a temporary folder not writable), processes compile side by side, as
    without it."""
    try:
        handle = os.open(COMPILE_LOCK, os.O_RDWR | os.O_CREAT, 0o666)
    except OSError:
        yield
        return
    try:
        fcntl.flock(handle, fcntl.LOCK_EX)
        yield
    finally:
        os.close(handle)  # releases the lock
