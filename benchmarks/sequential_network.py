"""Benchmark of the sequential-network learner: one network against many batched, and the paper's
rule against the refinement on the cyclic square.

Timing: the learning trials of ``cyclic-square`` (eq. 13 with the real plant, Pinocchio, at every
step) for one network, and for ``B`` networks (seeds) run as one batched Torch computation; per
trial, per network, and the speed-up per network. System identification (eq. 9) is timed apart:
its cost is the plant's responses to ``trials * batch`` random postures per network, which
batching does not reduce.

Variants (``--variants``): ``cyclic-square`` over ``--seeds`` seeds with the paper's parameters
and with :data:`~methods.sequential_network.params.REFINED`: seeds satisfied in recall, median
trials to tolerance, median smoothness and its ratio to the reference optimum, ``trajopt``'s best
over the same seeds, measured in the same run (or ``--optimum``). Prints Markdown tables.

    python benchmarks/sequential_network.py [--batch 64] [--trials 200] [--variants] [--seeds 20]
"""

from __future__ import annotations

import argparse
import dataclasses
import platform
import statistics
import time

import numpy as np
import torch

from methods.sequential_network import SequentialNetwork, SequentialNetworkParams, learner
from methods.sequential_network.params import REFINED
from workbench import evaluate, load_task, make
from workbench.measure.history import Recording
from workbench.model.task import Task

TASK = "cyclic-square"


def seconds_per_trial(task: Task, batch: int, trials: int) -> tuple[float, float]:
    """Seconds per learning trial of ``batch`` networks on ``task`` (``trials`` trials, no early
    stop, every sequence interspersed), and seconds of their system identification."""
    params = SequentialNetworkParams(trials=trials, stop_error=1e-12, patience=10 * trials)
    generators = [torch.Generator().manual_seed(seed) for seed in range(batch)]
    start = time.perf_counter()
    learned = learner.build(task, params, generators, list(range(batch)))
    identification = time.perf_counter() - start
    m = len(task.sequences)
    learned.net.add_plans(generators, m, params.init_scale, False)
    records = learner.TrialRecords(batch, m, Recording())
    start = time.perf_counter()
    info = learner.train(task, params, learned, list(range(m)), records)
    return (time.perf_counter() - start) / info["trials"][0], identification


def time_trials(batch: int, trials: int, repeats: int) -> tuple[float, float]:
    """:func:`seconds_per_trial` on :data:`TASK`, the median of ``repeats`` (and the last
    identification's seconds)."""
    task = load_task(TASK)
    runs = [seconds_per_trial(task, batch, trials) for _ in range(repeats)]
    return statistics.median(seconds for seconds, _ in runs), runs[-1][1]


def timing_table(batch: int, trials: int, repeats: int) -> None:
    single, single_id = time_trials(1, trials, repeats)
    many, many_id = time_trials(batch, trials, repeats)
    print(f"## Learning trials on {TASK}: {trials} trials, median of {repeats}\n")
    print("| networks | s per trial | ms per trial per network | speed-up per network | identification s per network |")
    print("|---:|---:|---:|---:|---:|")
    print(f"| 1 | {single:.5f} | {1e3 * single:.3f} | 1.0 | {single_id:.3f} |")
    print(f"| {batch} | {many:.5f} | {1e3 * many / batch:.3f} | {single * batch / many:.1f} | {many_id / batch:.3f} |")
    print()


def trajopt_optimum(task: Task, seeds: int) -> float:
    """The smallest smoothness of ``trajopt``'s satisfied solutions of ``task`` over ``seeds``
    seeds (its starts), as the compare study's best-known smoothness."""
    method = make("trajopt")
    return min(m.smoothness for m in (evaluate(task, method.solve(task, seed)) for seed in range(seeds)) if m.satisfied)


def variants_table(seeds: int, optimum: float | None) -> None:
    task = load_task(TASK)
    optimum = trajopt_optimum(task, seeds) if optimum is None else optimum
    print(f"## {TASK} over {seeds} seeds (batched); optimum {optimum:.4f}\n")
    print(
        "| variant | satisfied | median trials to tolerance | median smoothness | ratio to optimum "
        "| worst ratio | median trials | s per network |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|---:|")
    for name, overrides in (
        ("paper (defaults)", {}),
        ("refined (REFINED)", REFINED),
        ("refined, model Jacobian", dict(REFINED, refine_jacobian="model")),
    ):
        method = SequentialNetwork(dataclasses.replace(SequentialNetworkParams(), **overrides))
        start = time.perf_counter()
        rows = [evaluate(task, s) for s in method.solve_many(task, list(range(seeds)))]
        wall = time.perf_counter() - start
        smooth = [r.smoothness for r in rows]
        print(
            f"| {name} | {sum(r.satisfied for r in rows)}/{seeds} | "
            f"{np.nanmedian([r.iterations_to_tol for r in rows]):.0f} | {np.median(smooth):.4f} | "
            f"{np.median(smooth) / optimum:.3f} | {max(smooth) / optimum:.3f} | "
            f"{np.median([r.iterations for r in rows]):.0f} | {wall / seeds:.2f} |"
        )
    print()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batch", type=int, default=64, help="networks run batched")
    parser.add_argument("--trials", type=int, default=200, help="learning trials timed")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--variants", action="store_true", help="also compare the paper and refined variants")
    parser.add_argument("--seeds", type=int, default=20, help="seeds of the variants table")
    parser.add_argument(
        "--optimum", type=float, help="reference smoothness of cyclic-square (default: trajopt's best over the seeds)"
    )
    args = parser.parse_args()
    print(
        f"Python {platform.python_version()}, torch {torch.__version__}, "
        f"{torch.get_num_threads()} threads, {platform.processor() or platform.machine()}\n"
    )
    timing_table(args.batch, args.trials, args.repeats)
    if args.variants:
        variants_table(args.seeds, args.optimum)


if __name__ == "__main__":
    main()
