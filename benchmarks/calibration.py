"""A fixed calibration workload: how fast this machine runs right now, against when it was quiet.

The machine is shared, so a job's seconds say little alone. :func:`calibrate` times one fixed
workload that uses none of the project's code (Python loops and small NumPy operations, the mix
the workbench's own code runs), once in each of ``processes`` processes at the same time (one per
core, so that a load on either core shows), and returns the mean seconds. Timed beside a job
(before and after it), it turns the job's seconds into *quiet-equivalent* seconds::

    quiet_equivalent = seconds * QUIET_SECONDS / calibration

:data:`QUIET_SECONDS` is the workload's seconds on this project's 2-core machine with nothing else
running (the minimum of five calibrations, 2026-12-24). A job that needs both cores and a
workload that needs one scale alike under a load of whole cores, which is the load of this
machine; the figure is an estimate, stated as such beside the raw seconds.

    python benchmarks/calibration.py      # prints one calibration and its ratio to quiet
"""

from __future__ import annotations

import multiprocessing
import statistics
import time

import numpy as np

QUIET_SECONDS = 0.80
"""Seconds of :func:`workload` on the quiet 2-core machine, both cores at once (see above)."""


def workload() -> float:
    """The fixed workload: seconds of 2,000,000 Python-level additions and 200,000 small NumPy
    operations (norms, products and stacks of 7-vectors and 7 x 7 matrices), seeded."""
    rng = np.random.default_rng(0)
    a, v = rng.standard_normal((7, 7)), rng.standard_normal(7)
    begin = time.perf_counter()
    total = 0
    for k in range(2_000_000):
        total += k % 7
    for _ in range(50_000):
        v = a @ v
        v = v / np.linalg.norm(v)
        np.stack([v, v])
        np.outer(v, v).sum()
    return time.perf_counter() - begin


def _timed(_: int) -> float:
    return workload()


def calibrate(processes: int = 2, rounds: int = 5) -> float:
    """Mean seconds of :func:`workload` run in ``processes`` processes at once, the median of
    ``rounds`` such runs."""
    context = multiprocessing.get_context("spawn")
    with context.Pool(processes) as pool:
        pool.map(_timed, range(processes))  # the processes' start-up and imports, untimed
        return statistics.median(statistics.fmean(pool.map(_timed, range(processes))) for _ in range(rounds))


def quiet_equivalent(seconds: float, calibration: float) -> float:
    """``seconds`` measured while the workload took ``calibration`` seconds, as seconds on the
    quiet machine."""
    return seconds * QUIET_SECONDS / calibration


if __name__ == "__main__":
    measured = calibrate()
    slower = measured / QUIET_SECONDS
    print(f"calibration {measured:.3f} s (quiet {QUIET_SECONDS:.3f} s): the machine runs {slower:.2f}x slower")
