"""The registered method ``sequential-network``: Jordan's (1988) learner through the workbench
interface.

``solve(task, seed)`` learns the task with one network and returns its recall;
:meth:`SequentialNetwork.solve_many` learns it with one network per seed as one batched Torch
computation, each network giving the numbers of its own ``solve``. The learned networks stay on
the instance (``learned_``), so a study can go on learning a second task (``warm_start``), or
:meth:`SequentialNetwork.recall` them from other states or with other state dynamics.

Torch is imported by the functions that need it, so that registering the method stays light.
"""

from __future__ import annotations

from dataclasses import replace
from typing import TYPE_CHECKING, Literal

import numpy as np

from methods.sequential_network.params import SequentialNetworkParams
from workbench.errors import WorkbenchError
from workbench.interface.method import KnownFailure, Method
from workbench.measure.solution import Solution
from workbench.model.task import Task

if TYPE_CHECKING:
    from methods.sequential_network.learner import Learned


ROBOT_FROZEN = {"model_hidden_units": 64, "model_trials": 20000}
"""What sets compare-robots' frozen-model learner apart (its overrides), for its known failures."""


class SequentialNetwork(Method):
    """The paper's sequential network with a learned forward model, trained by eq. (13).

    Attributes:
        learned_: What the last ``solve`` / ``solve_many`` learned (networks, frozen forward
            models, plans by sequence name), or absent before the first call.
        seeds_: The seeds of those networks.
    """

    Params = SequentialNetworkParams
    unit = "trial"
    batched = True
    known_failures = {
        "four-squares": KnownFailure(
            "four sequences on one network of four hidden units learn too slowly under gradient "
            "descent with momentum: seed 0 stalls after 669 trials (no 1 % progress in 500) with "
            "a recall error of 0.41; optimizer=adam, update=pass, learning_rate=0.1, trials=3000 "
            "satisfies 3 of seeds 0-3 (recall errors 0.002-0.007; the fourth stalls at 0.0102); over "
            "seeds 0-9 the recall errors at the defaults range from 0.025 to 0.83",
            max_error=(0.02, 0.9),
            when={"hidden_units": 4, "optimizer": "momentum"},
        ),
        # The robot tasks, with compare-robots' settings for the paper's frozen model
        # (studies/compare_robots.py): a 64-unit forward model identified over 20000 trials of the
        # whole joint box (RMS error 0.18-0.19 m over the Panda's), Adam at 0.01, up to 6000 trials.
        "panda-circle": KnownFailure(
            "the recall misses the circle with the tool down: max error 1.64 at seed 0 (the tool's tilt, a unit "
            "vector's component, the worst), median 0.082 over seeds 0-9 (0.015 to 1.64) against the tolerance "
            "0.01, after 1505-6000 trials; position alone (no tilt) came within 1.1-3.5 cm",
            max_error=(0.01, 2.5),
            when=ROBOT_FROZEN,
        ),
        "ur5-square": KnownFailure(
            "the postures barely move from a poor mean: max error 0.137 m at seed 0, median 0.18 m over seeds "
            "0-9 (0.11 to 1.40) against the tolerance 0.01 (one UR5 unit is 2 pi rad)",
            max_error=(0.05, 2.0),
            when=ROBOT_FROZEN,
        ),
    }

    def setup(self, task: Task) -> None:
        """Import Torch and the learner (a process's first import of Torch takes seconds)."""
        import methods.sequential_network.learner  # noqa: F401

    def solve(self, task: Task, seed: int) -> Solution:
        """Learn ``task`` with one network from ``seed`` and return its recall."""
        return self.solve_many(task, [seed])[0]

    def solve_many(self, task: Task, seeds: list[int]) -> list[Solution]:
        """Learn ``task`` with one independent network per seed, batched; per seed its Solution."""
        from methods.sequential_network.learner import learn

        previous = self._previous(task, len(seeds)) if self.params.warm_start else None
        self.learned_, solutions = learn(task, self.params, list(seeds), previous)
        self.seeds_ = list(seeds)
        return solutions

    def repeat(self, task: Task, solutions: list[Solution], cycles: int) -> list[list[np.ndarray | None]]:
        """The learned networks running on: each cyclic sequence recalled for ``cycles`` periods
        from the recall's start state (the first period is the solution's ``x``), its last period
        per network."""
        last = []
        for sequence in task.sequences:
            if sequence.cyclic:
                (run,) = self.recall(replace(task, sequences=(sequence,)), n_steps=cycles * len(sequence))
                last.append(run[:, -len(sequence) :])
            else:
                last.append(None)
        return [[None if x is None else x[b] for x in last] for b in range(len(solutions))]

    def recall(
        self,
        task: Task,
        n_steps: int | None = None,
        state: np.ndarray | None = None,
        phase: float | None = None,
        radius: float | None = None,
        feedback: Literal["target", "sensed"] | None = None,
    ) -> list[np.ndarray]:
        """Run the learned networks freely on the plans of ``task``'s sequences.

        Args:
            task: Its sequences name the plans (sequences the networks have learned).
            n_steps: Steps per sequence (default: the sequence's length).
            state: Start state (B, S) or (S,) instead of the trials' (``<0, 1>``, or with
                ``start_state = "periodic"`` the state's periodic orbit under ``dynamics``),
                e.g. random, to see the learned cycle attract.
            phase, radius: Replace the state units' ``atan(xi / mu)`` and ``r``. Interpolation
                (Figure 13): a quarter of the phase over four times the steps advances the state
                by a quarter step per output, so three outputs fall between learned postures.
            feedback: ``target`` (the target units' outputs) or ``sensed`` (the plant's
                endpoint); default the ``recall_feedback`` parameter.

        Returns:
            Per sequence, the articulatory units (B, n_steps, dof) of the B learned networks.
        """
        import torch

        from methods.sequential_network.network import StateDynamics
        from methods.sequential_network.trial import free_run, start_state

        learned = self._previous(task, None)
        dynamics = learned.net.dynamics
        if phase is not None or radius is not None:
            old_phase = float(np.arctan2(dynamics.xi, dynamics.mu))
            old_radius = float(np.hypot(dynamics.mu, dynamics.xi))
            dynamics = StateDynamics.from_phase(
                old_phase if phase is None else phase,
                old_radius if radius is None else radius,
                dynamics.beta,
                dynamics.target_dim,
                dynamics.articulatory,
                dynamics.decay,
            )
        B = learned.net.weights["hidden.weight"].shape[0]

        def start(sequence) -> torch.Tensor | None:
            s = start_state(sequence, dynamics, self.params.start_state) if state is None else state
            return None if s is None else torch.as_tensor(np.broadcast_to(s, (B, dynamics.size)).copy())

        return [
            free_run(
                learned.net,
                learned.model,
                task,
                learned.plan_index(s.name),
                n_steps or len(s),
                feedback or self.params.recall_feedback,
                start(s),
                dynamics,
            )
            for s in task.sequences
        ]

    def _previous(self, task: Task, batch: int | None) -> Learned | None:
        """The learned state if it fits ``task``'s plant (and ``batch`` networks), for warm
        starts (``None`` before the first solve) and recall (an error if missing)."""
        learned = getattr(self, "learned_", None)
        if learned is None:
            if batch is None:
                raise WorkbenchError("sequential-network has not learned anything yet: call solve first")
            return None
        if (learned.dof, learned.target_dim) != (task.plant.dof, task.plant.target_dim):
            raise WorkbenchError(
                f"the learned networks drive a plant of {learned.dof} units and {learned.target_dim} "
                f"targets; task {task.name!r} has {task.plant.dof} and {task.plant.target_dim}"
            )
        B = learned.net.weights["hidden.weight"].shape[0]
        if batch is not None and B != batch:
            raise WorkbenchError(f"warm start needs {B} seeds, as learned; got {batch}")
        if batch is None:
            unknown = [s.name for s in task.sequences if s.name not in learned.plan_names]
            if unknown:
                raise WorkbenchError(f"no plan learned for sequence(s) {', '.join(unknown)}")
        return learned
