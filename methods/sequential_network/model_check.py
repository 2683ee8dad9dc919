"""The forward model checked against the plant: held-out value and Jacobian errors, and the rule
that re-identifies a model that did not learn (beyond the paper).

The paper ends identification when "the average discrepancy was judged to be sufficiently
small". Here every network's model is measured on postures it never trained on, drawn from a
stream of its own (:func:`stream`), so that measuring changes no number the network computes:

- the *value error*, the RMS over the sample of ``|c'(x) - c(x)|`` (workspace units), and its
  *normalised* form, divided by the RMS spread of ``c(x)`` about its mean over the same sample
  (a model that predicts the mean scores 1);
- the *Jacobian error*, ``|J' - J|_F / |J|_F`` summed over the sample (each sum of squares
  first), with ``J = dc/dx`` the plant's and ``J' = dc'/dx`` the model's: the model only ever
  multiplies an error by ``J'^T`` (eq. 7), so this is the figure that decides how the learner
  descends.

These are never a training signal. The one decision taken on them is :func:`identify_checked`'s:
while a network's normalised value error on a check sample of its identification box exceeds
``model_fit_limit`` (a number fixed in advance, never relative to other seeds, so that a seed's
result does not depend on its batch), identify that network again from a fresh stream derived
from its seed, at most ``model_retries`` times, and keep its best model. What the rows report is
measured apart, on samples from other streams (:attr:`Stream.DIAGNOSTIC`): the model the learner
uses (after any distortion) on the whole box, and after learning at the recall's postures.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, replace

import numpy as np
import torch

from methods.sequential_network.forward_model import (
    MODEL_WEIGHTS,
    ForwardModel,
    Identification,
    articulatory_box,
    identify,
    plant_fk,
)
from methods.sequential_network.params import SequentialNetworkParams
from workbench.model.plants import Plant

CHECK_POSTURES = 256
"""Held-out postures per network for the value errors."""
JACOBIAN_POSTURES = 64
"""Of them, the first this many for the Jacobian errors (a plant Jacobian each)."""


class Stream(enum.IntEnum):
    """The purposes a network draws random numbers for apart from its learning stream."""

    CHECK = 1
    REIDENTIFY = 2
    PROBES = 3
    DIAGNOSTIC = 4


def stream(seed: int, purpose: Stream, attempt: int = 0) -> torch.Generator:
    """A generator for one ``purpose`` (and ``attempt``) of the network of ``seed``, derived by
    NumPy's ``SeedSequence`` from all three, independent of the stream the network learns from."""
    state = np.random.SeedSequence([int(seed), int(purpose), int(attempt)]).generate_state(1, np.uint64)[0]
    return torch.Generator().manual_seed(int(state) >> 1)


@dataclass(frozen=True)
class ModelFit:
    """How well ``B`` models match the plant on a sample of postures, per network (B,).

    Attributes:
        value_rms: RMS of ``|c'(x) - c(x)|``, workspace units.
        spread: RMS of ``|c(x) - mean c|``, workspace units.
        jacobian_error: ``|J' - J|_F / |J|_F`` over the sample (a fraction).
    """

    value_rms: np.ndarray
    spread: np.ndarray
    jacobian_error: np.ndarray

    @property
    def normalised(self) -> np.ndarray:
        """``value_rms / spread`` (B,): 1 for a model that predicts the mean."""
        return self.value_rms / np.maximum(self.spread, 1e-12)


def model_fit(model: ForwardModel, plant: Plant, x: torch.Tensor, jacobians: int = JACOBIAN_POSTURES) -> ModelFit:
    """The :class:`ModelFit` of ``model`` at postures ``x`` (B, N, dof), the Jacobian error at
    the first ``jacobians`` of them (0: values only, the Jacobian error NaN, no plant Jacobian
    taken)."""
    B, N, D = x.shape
    y = plant_fk(plant)(x.reshape(-1, D).numpy()).reshape(B, N, -1)
    with torch.no_grad():
        predicted = model(x).numpy()
    return ModelFit(
        value_rms=np.sqrt(np.mean(np.sum((predicted - y) ** 2, axis=-1), axis=1)),
        spread=np.sqrt(np.mean(np.sum((y - y.mean(1, keepdims=True)) ** 2, axis=-1), axis=1)),
        jacobian_error=_jacobian_error(model, plant, x[:, :jacobians]) if jacobians else np.full(B, np.nan),
    )


def _jacobian_error(model: ForwardModel, plant: Plant, x: torch.Tensor) -> np.ndarray:
    """``|J' - J|_F / |J|_F`` (B,) over the postures ``x`` (B, N, dof), sums of squares first."""
    with torch.no_grad():
        J_model = model.jacobian(x).numpy()
    J = np.asarray(plant.jacobian(x.reshape(-1, x.shape[-1]).numpy())).reshape(J_model.shape)
    return np.sqrt(np.sum((J_model - J) ** 2, axis=(1, 2, 3)) / np.sum(J**2, axis=(1, 2, 3)))


def held_out(plant: Plant, seeds: list[int], span: float = 1.0, purpose: Stream = Stream.CHECK) -> torch.Tensor:
    """Each network's :data:`CHECK_POSTURES` held-out postures (B, N, dof), uniform in ``span``
    of the box (:func:`articulatory_box`), from its ``purpose`` stream (:attr:`Stream.CHECK`,
    which the re-identification rule reads, or :attr:`Stream.DIAGNOSTIC`, which only reports); for
    one seed the same unit draws whatever ``span`` is."""
    lower, upper = (torch.as_tensor(bound) for bound in articulatory_box(plant, span))
    draws = [stream(seed, purpose) for seed in seeds]
    unit = torch.stack([torch.rand(CHECK_POSTURES, plant.dof, generator=g, dtype=torch.float64) for g in draws])
    return lower + (upper - lower) * unit


@dataclass(frozen=True)
class CheckedIdentification:
    """Identification and its check, per network.

    Attributes:
        identification: The models: a re-identified network's best attempt by the check.
        attempts: Identifications each network took (B,), 1 when the first passed.
        fit: The models' fit on the identification box's check sample, the one the rule reads
            (values only: its Jacobian error is NaN).
        check_evaluations: Plant evaluations the checks made (B,): :data:`CHECK_POSTURES` a check
            when the rule can re-identify (``model_retries > 0``), 0 when the check decides
            nothing and is a diagnostic only.
    """

    identification: Identification
    attempts: np.ndarray
    fit: ModelFit
    check_evaluations: np.ndarray


def identify_checked(
    plant: Plant, seeds: list[int], generators: list[torch.Generator], params: SequentialNetworkParams
) -> CheckedIdentification:
    """Identify one model per network from its ``generators`` entry (eq. 9), measure each on its
    check sample, and re-identify, from :attr:`Stream.REIDENTIFY` streams, the networks whose
    normalised value error exceeds ``params.model_fit_limit``, up to ``params.model_retries``
    times, keeping each network's best model by that error."""

    def fit_models(streams: list[torch.Generator]) -> Identification:
        return identify(
            plant,
            streams,
            params.model_hidden_units,
            params.model_trials,
            params.model_batch,
            params.model_rate,
            params.model_momentum,
            params.init_scale,
            params.model_optimizer,
            params.model_span,
        )

    found = fit_models(generators)
    sample = held_out(plant, seeds, params.model_span)
    fit = model_fit(found.model, plant, sample, jacobians=0)  # the rule reads the values only
    attempts = np.ones(len(seeds), dtype=int)
    for attempt in range(1, params.model_retries + 1):
        rows = np.flatnonzero(fit.normalised > params.model_fit_limit)
        if not len(rows):
            break
        again = fit_models([stream(seeds[b], Stream.REIDENTIFY, attempt) for b in rows])
        refit = model_fit(again.model, plant, sample[rows], jacobians=0)
        better = refit.normalised < fit.normalised[rows]
        found = _replace_rows(found, rows, again, better)
        fit = _replace_fit(fit, rows[better], _rows_of(refit, better))
        attempts[rows] += 1
    checks = attempts * CHECK_POSTURES if params.model_retries else np.zeros_like(attempts)
    return CheckedIdentification(found, attempts, fit, checks)


def _replace_rows(found: Identification, rows: np.ndarray, again: Identification, better: np.ndarray) -> Identification:
    """``found`` with the networks ``rows[better]`` taken from ``again`` (the identifications of
    ``rows``, in order), and the plant evaluations of every attempt counted."""
    index = torch.from_numpy(rows[better])
    kept = torch.from_numpy(better)
    tensors = {}
    for name in (*MODEL_WEIGHTS, "lo", "hi"):
        tensor = getattr(found.model, name).clone()
        tensor[index] = getattr(again.model, name)[kept]
        tensors[name] = tensor
    rms, curve, evaluations = found.rms_error.copy(), found.curve.copy(), found.evaluations.copy()
    rms[rows[better]], curve[rows[better]] = again.rms_error[better], again.curve[better]
    evaluations[rows] += again.evaluations
    return Identification(replace(found.model, **tensors), rms, curve, evaluations)


def _rows_of(fit: ModelFit, rows: np.ndarray) -> ModelFit:
    """The networks ``rows`` (an index or a mask) of ``fit``."""
    return ModelFit(fit.value_rms[rows], fit.spread[rows], fit.jacobian_error[rows])


def _replace_fit(fit: ModelFit, rows: np.ndarray, again: ModelFit) -> ModelFit:
    """``fit`` with the networks ``rows`` taken from ``again``."""
    fields = {}
    for name in ("value_rms", "spread", "jacobian_error"):
        values = getattr(fit, name).copy()
        values[rows] = getattr(again, name)
        fields[name] = values
    return ModelFit(**fields)
