"""The per-network state of ``B`` sequential networks while they learn: phases, progress, the
refinement's multipliers, and the choice of ``lambda``.

Phases of a network (:class:`Phase`), moved at the end of every update (:meth:`Training.advance`)::

    LEARN  --stop condition met-->       REFINE (refine_trials > 0), else DONE
    LEARN  --trials spent, or stalled--> DONE
    REFINE --refine_trials done-->       SETTLE
    SETTLE --stop condition met-->       DONE
    any    --weights not finite-->       DONE  (:meth:`Training.stop_diverged`)

The loop itself ends after ``trials + refine_trials`` trials, whatever phase a network is in.

- *learn*: ``lambda = kappa E``, the paper's rule: proportional to the trial's total
  configurational error ``E``, so that it vanishes as the constraints are met. It ends when
  every sequence's latest learning error is within ``stop_error * tolerance`` (the weights that
  performed those trials are kept), when ``trials`` are spent, or when the largest error has not
  fallen by :data:`PROGRESS` for ``patience`` trials.
- *refine* (beyond the paper, ``refine_trials > 0``): the paper's rule lets ``lambda`` vanish
  before the trajectory is smooth. For ``refine_trials`` trials ``lambda`` is held at
  ``max(kappa E, lambda_floor)`` and the constraints are kept met by multipliers (the method of
  multipliers, an integral action): the error is sent back from shifted targets
  ``y* + mu_i``, with ``mu_i <- mu_i + multiplier_rate H_i (y*_i - c(x_i))`` after every trial,
  so that at rest ``c(x_i) = y*_i`` and ``mu_i`` balances the smoothness gradient; optionally
  through the plant's Jacobian (``refine_jacobian``), whose stationary points are the true
  constrained optima (the model's Jacobian error moves them).
- *settle*: the paper's rule again, without multipliers (still through the plant's Jacobian if
  ``refine_jacobian = "plant"``), until the stop condition holds.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np

from methods.sequential_network.params import SequentialNetworkParams

PROGRESS = 0.01
"""Relative improvement of the best learning error that counts as progress for ``patience``."""


class Phase(enum.IntEnum):
    """The phase of a network (the module's table). The per-network arrays are compared with a
    member's ``value``: NumPy compares a plain int several times faster than an ``IntEnum``."""

    LEARN = 0
    REFINE = 1
    SETTLE = 2
    DONE = 3


@dataclass
class Training:
    """``B`` networks' learning state, every field per network.

    Attributes:
        phase: Each network's :class:`Phase` (B,).
        lambdas: Each trial's ``lambda`` (trials + refine_trials, B).
        errors: The learning error of each sequence's latest trial (B, m), workspace units.
        shifts: Per sequence, the multipliers ``mu_i`` (B, n, K), workspace units.
        refined: Refinement trials done (B,).
        refine_start: The trial after which refinement began, -1 if it has not (B,).
        trials: Trials each network performed (B,).
        evaluations: Plant evaluations those trials made (B,): one per step performed.
        jacobians: Plant Jacobians they took (B,): one per step sent back through the plant's
            Jacobian (``jacobian`` or ``refine_jacobian`` = ``plant``).
        diverged: The trial after which the weights became non-finite, 0 if never (B,).
        best: The best largest learning error so far (B,).
        last_progress: The trial (from 0) of the last improvement by :data:`PROGRESS` (B,).
    """

    phase: np.ndarray
    lambdas: np.ndarray
    errors: np.ndarray
    shifts: list[np.ndarray]
    refined: np.ndarray
    refine_start: np.ndarray
    trials: np.ndarray
    evaluations: np.ndarray
    jacobians: np.ndarray
    diverged: np.ndarray
    best: np.ndarray
    last_progress: np.ndarray

    @classmethod
    def start(cls, networks: int, sequence_lengths: list[int], target_dim: int, total_trials: int) -> Training:
        """``networks`` networks about to learn sequences of ``sequence_lengths`` steps, for at
        most ``total_trials`` trials."""
        B = networks
        return cls(
            phase=np.full(B, Phase.LEARN, dtype=int),
            lambdas=np.empty((total_trials, B)),
            errors=np.full((B, len(sequence_lengths)), np.nan),
            shifts=[np.zeros((B, n, target_dim)) for n in sequence_lengths],
            refined=np.zeros(B, dtype=int),
            refine_start=np.full(B, -1),
            trials=np.zeros(B, dtype=int),
            evaluations=np.zeros(B, dtype=int),
            jacobians=np.zeros(B, dtype=int),
            diverged=np.zeros(B, dtype=int),
            best=np.full(B, np.inf),
            last_progress=np.zeros(B, dtype=int),
        )

    @property
    def active(self) -> np.ndarray:
        """The networks still learning (B,): not :attr:`Phase.DONE`."""
        return self.phase != Phase.DONE.value

    def plant_rows(self, params: SequentialNetworkParams) -> np.ndarray | None:
        """The networks (B,) that send the error back through the plant's Jacobian in their
        current phase, or ``None`` when none can."""
        if params.jacobian == "plant":
            return np.ones(len(self.phase), dtype=bool)
        return self.phase != Phase.LEARN.value if params.refine_jacobian == "plant" else None

    def step_multipliers(self, j: int, residual: np.ndarray, params: SequentialNetworkParams) -> np.ndarray | None:
        """The refining networks' multipliers ``mu_i`` for this trial of sequence ``j`` (B, n, K;
        0 for the others), or ``None`` when none is refining; then each refining network's
        ``mu_i <- mu_i + multiplier_rate H_i (y*_i - c(x_i))`` from this trial's ``residual``
        (B, n, K), and its refinement trial counted."""
        refining = self.phase == Phase.REFINE.value
        if not (params.refine_trials and refining.any()):
            return None
        shift = np.where(refining[:, None, None], self.shifts[j], 0.0)
        self.refined += refining
        self.shifts[j] += params.multiplier_rate * refining[:, None, None] * residual
        return shift

    def smoothness_weight(self, t: int, E: np.ndarray, params: SequentialNetworkParams) -> np.ndarray:
        """Trial ``t``'s ``lambda`` (B,), kept in :attr:`lambdas`: the paper's ``lambda = kappa E``
        for the trial's configurational error ``E`` (B,), held at least at ``lambda_floor`` while
        refining."""
        lam = np.multiply(params.lambda_gain, E, out=self.lambdas[t])
        if params.refine_trials:
            np.copyto(lam, np.maximum(lam, params.lambda_floor), where=self.phase == Phase.REFINE.value)
        return lam

    def count_evaluations(self, steps: int, params: SequentialNetworkParams) -> None:
        """A trial of ``steps`` steps performed by the networks still learning: ``steps`` plant
        evaluations each, and as many plant Jacobians for those whose phase sends the error back
        through the plant's (:meth:`plant_rows`)."""
        self.evaluations += self.active * steps
        rows = self.plant_rows(params)
        if rows is not None:
            self.jacobians += (self.active & rows) * steps

    def advance(self, t: int, stop_error: float, params: SequentialNetworkParams) -> None:
        """The end of an update after trial ``t`` (from 0): record progress and move each network
        to its next phase (the module's table), with the stop condition ``stop_error``
        (workspace units) on the largest of its sequences' latest errors."""
        active, error = self.active, self.errors.max(1)
        improved = error < (1 - PROGRESS) * self.best  # NaN compares False
        self.best[improved], self.last_progress[improved] = error[improved], t
        met = active & (error <= stop_error)
        stalled = active & (t - self.last_progress >= params.patience)
        spent = t + 1 >= params.trials
        refining = self.phase == Phase.REFINE.value
        if not (spent or met.any() or stalled.any() or refining.any()):
            return  # no network can change phase: the common case, kept cheap
        learning, settling = self.phase == Phase.LEARN.value, self.phase == Phase.SETTLE.value
        refine = learning & met & (params.refine_trials > 0)
        self.phase[learning & met & (params.refine_trials == 0)] = Phase.DONE
        self.phase[learning & ~met & (stalled | spent)] = Phase.DONE
        self.phase[refine] = Phase.REFINE
        self.phase[refining & (self.refined >= params.refine_trials)] = Phase.SETTLE
        self.phase[settling & met] = Phase.DONE
        self.refine_start[refine] = t + 1

    def stop_diverged(self, broken: np.ndarray, t: int) -> None:
        """Stop the networks ``broken`` (B,), whose weights became non-finite after trial ``t``."""
        self.diverged[broken & self.active] = t + 1
        self.phase[broken] = Phase.DONE

    def info(self) -> dict[str, list]:
        """Per network: trials performed, the trial refinement began after (``None``: never),
        the last trial's ``lambda``, the trial after which it diverged (``None``: never), the
        plant evaluations of the trials (``plant_evaluations``; the learner adds identification's,
        the check's and the probes') and the plant Jacobians they took (``plant_jacobians``)."""
        return {
            "trials": self.trials.tolist(),
            "plant_evaluations": self.evaluations.tolist(),
            "plant_jacobians": self.jacobians.tolist(),
            "refine_start": [int(r) if r >= 0 else None for r in self.refine_start],
            "final_lambda": self.lambdas[self.trials - 1, np.arange(len(self.trials))].tolist(),  # all ran trial 1
            "diverged_at": [int(d) or None for d in self.diverged],
        }
