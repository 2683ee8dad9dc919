"""What a method's history costs: time and memory of its records, and of their evaluation.

For each method on a task, side by side in one process and alternating so that load drifts hit
both alike: ``solve`` with every record kept (``record_every = 1``) against ``solve`` keeping only
the last (a stride larger than any run), the median of ``--repeats`` each; the records' count
and bytes (their arrays); and the time the workbench takes to evaluate them
(:func:`workbench.measure.metrics.judge`). Prints a Markdown table.

    python -m benchmarks.history_cost [--tasks cyclic-square four-squares] [--repeats 5] [--circle 256 4096]
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from workbench.interface.registry import make
from workbench.measure.history import recording_of_solve
from workbench.measure.metrics import judge
from workbench.model.standard_tasks import load_task
from workbench.model.task import Task

EVERYTHING, ONLY_THE_LAST = 1, 10**9  # record strides


def timed_solve(method_name: str, task: Task, every: int):
    """One solve with stride ``every``: (seconds, solution), setup paid before."""
    method = make(method_name)
    method.setup(task)
    with recording_of_solve(every) as clock:
        solution = method.solve(task, 0)
        return clock.seconds(), solution


def record_bytes(solution) -> int:
    """Bytes held by the arrays of the solution's history records."""
    return sum(x.nbytes for record in solution.history for x in record.x if x is not None)


def measure(method_name: str, task: Task, repeats: int) -> dict:
    """Median seconds with every record and with the last only; records, bytes, evaluation."""
    times = {EVERYTHING: [], ONLY_THE_LAST: []}
    solution = None
    for _ in range(repeats):
        for every in (EVERYTHING, ONLY_THE_LAST):
            seconds, solved = timed_solve(method_name, task, every)
            times[every].append(seconds)
            if every == EVERYTHING:
                solution = solved
    start = time.perf_counter()
    judge(task, solution)
    evaluation = time.perf_counter() - start
    full, last = statistics.median(times[EVERYTHING]), statistics.median(times[ONLY_THE_LAST])
    records = len(solution.history)
    return {
        "records": records,
        "bytes": record_bytes(solution),
        "full": full,
        "last": last,
        "per_record_us": 1e6 * (full - last) / max(1, records - 1),
        "evaluation": evaluation,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--methods",
        nargs="+",
        default=["pseudoinverse", "jacobian-transpose", "trajopt", "sequential-network", "direct-inverse"],
    )
    parser.add_argument("--tasks", nargs="+", default=["cyclic-square", "four-squares"])
    parser.add_argument(
        "--circle",
        nargs="*",
        type=int,
        default=[256],
        help="also trajopt on circles of these many steps (benchmarks.trajopt)",
    )
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    cases = [(m, load_task(t)) for t in args.tasks for m in args.methods]
    if args.circle:
        from benchmarks.trajopt import circle_task  # needs SciPy (the bench extra)

        cases += [("trajopt", circle_task(n)) for n in args.circle]
    print(
        "| method | task | records | record bytes | solve, every record (s) | solve, last only (s) "
        "| ratio | per record (us) | evaluation (s) |"
    )
    print("|---|---|---:|---:|---:|---:|---:|---:|---:|")
    for method_name, task in cases:
        m = measure(method_name, task, args.repeats)
        print(
            f"| {method_name} | {task.name} | {m['records']} | {m['bytes']:,} | {m['full']:.4g} | {m['last']:.4g} "
            f"| {m['full'] / m['last']:.3f} | {m['per_record_us']:.3g} | {m['evaluation']:.3g} |"
        )
    print(f"\nnumpy {np.__version__}; medians of {args.repeats} alternating runs each")


if __name__ == "__main__":
    main()
