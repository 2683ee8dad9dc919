"""The parameters of the sequential-network learner, every one documented with its paper source.

This module imports no Torch, so that registering the method stays light.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal


@dataclass(frozen=True)
class SequentialNetworkParams:
    """Parameters of :class:`~methods.sequential_network.method.SequentialNetwork`.

    Architecture ("Sequential networks", "Simulations"; Figures 2-4):

    Attributes:
        plan_units: Plan units, fed by the external input and constant within a sequence (6).
        hidden_units: Logistic (0..1) hidden units of the sequential subnetwork (4).
        plans: ``random``: one fixed random plan vector per sequence, uniform in [-1, 1]^P,
            from the seed. ``learned``: one *local* plan unit per sequence (a standard basis
            vector) feeding ``plan_units`` *distributed* plan units, logistic with asymptotes
            -1 and 1, whose weights are learned from the error reaching them (footnotes 20-21).
        phase: Phase angle ``atan(xi / mu)`` of the state oscillators, radians; ``None`` gives
            ``2 pi / n`` with ``n`` the longest sequence of the task, so that an n-step cyclic
            sequence is one period.
        radius: ``r = sqrt(mu^2 + xi^2)``, the modulus of the eigenvalues ``mu +- i xi``;
            < 1 makes the oscillator decay towards its driven orbit.
        feedback_gain: ``beta``, the fixed gain of the recurrent connections from the target
            units (and from the articulatory units, with ``articulatory_feedback``) to the
            state units. Small, because in recall the state receives the model's outputs,
            ``y*`` plus the model's error, where learning fed it ``y*``; the smaller ``beta``,
            the less that error moves the recalled state (0.05 was chosen on ``cyclic-square``
            against 0.1 for the worst recall error over 20 seeds).
        articulatory_feedback: Add one state unit per articulatory unit, a first-order linear
            filter ``s <- articulatory_decay * s + beta * x`` (footnote 21).
        articulatory_decay: The auto-connection of those filter units, in [0, 1).
        start_state: Where every trial (and the recall) of a cyclic sequence starts the state
            units: ``unit``: ``<0, 1>`` per oscillator pair ("Simulations"), so that a trial of
            decaying oscillators (``radius < 1``) is a transient that never repeats;
            ``periodic``: the start of the state's periodic orbit when teacher forcing feeds
            back ``y*_1 .. y*_n`` over and over, so that every trial is one period of the
            orbit the learned cycle runs on (needs ``radius < 1``, fixed targets and no
            articulatory feedback). Sequences that are not cyclic start at ``<0, 1>``.
        init_scale: Weights start uniform in ``[-init_scale, init_scale]``, biases at 0
            (learned plan weights at a tenth of that: "small random values").

    Forward model (system identification, "Nonlinear constraints", eq. 9):

    Attributes:
        model_hidden_units: Logistic hidden units of the model subnetwork (4).
        model_trials: Identification trials, each one gradient step of eq. (9) (2000).
        model_batch: Random articulatory vectors per identification trial, uniform within the
            plant's bounds.
        model_rate: Learning rate of identification (gradient of the batch-mean ``E_m``).
        model_momentum: Momentum of identification.
        model_distortion: After identification, add Gaussian noise to every weight and bias
            tensor of the frozen model with ``fraction`` of that tensor's mean power (the
            paper's "Inaccuracies in the model" used 0.5); 0 for none.
        jacobian: ``model``: the error is sent back through the frozen model's Jacobian
            transpose (the paper); ``plant``: the plant's true Jacobian instead, in every phase
            (a study option: eq. 8 with known kinematics).
        model_optimizer: ``momentum`` (the paper's steepest descent with ``model_momentum = 0``)
            or ``adam`` (Kingma and Ba 2015; step ``model_rate``, ``beta_1 = model_momentum``): the
            same ``E_m``, better conditioned when the target units span very different ranges.
        model_span: Identification draws its postures uniform in this fraction of the
            articulatory box about its centre (1: the whole box, the paper's "uniform
            distribution"); below 1, motor babbling about the rest posture, for arms whose whole
            joint box no small model fits (the UR5's joints turn through 4 pi).

    Checked identification (beyond the paper; :mod:`~methods.sequential_network.model_check`):
    every network's model is measured against the plant on a held-out sample drawn from a stream
    of its own (so the rows do not change), on the whole box and on the task's region (the
    recall's postures), and recorded in the row's ``info``; these figures are never a training
    signal.

    Attributes:
        model_retries: Re-identify a network's model, from a fresh stream derived from its
            seed, while its held-out normalised value error (RMS of ``|c'(x) - c(x)|`` over the
            RMS spread of ``c(x)`` about its mean, on a check sample of the identification box,
            ``model_span``) exceeds ``model_fit_limit``, at most this many times, keeping its best
            model (0: never, the paper).
        model_fit_limit: The largest normalised value error identification accepts (a fraction;
            a model that predicts the mean scores 1), fixed in advance, never relative to other
            seeds.

    Learning the model on the learner's own experience (beyond the paper: Jordan and Rumelhart
    1992, "Forward models: supervised learning with a distal teacher", who train the forward
    model on the postures the controller produces; derivative matching after Czarnecki et al.
    2017, "Sobolev training for neural networks"; :mod:`~methods.sequential_network.online`):

    Attributes:
        model_refit: ``none`` (the paper: the model stays frozen); ``values``: after each
            trial, its executed postures and the plant's outputs for them, and ``probes`` noisy
            probes of each, join a replay buffer the model is fitted to (eq. 9 on the
            buffer); ``derivatives``: the model's differences along the probes,
            ``c'(x + delta) - c'(x)``, are fitted to the plant's, per ``|delta|`` (for small
            ``delta`` its directional derivative ``J'(x) u`` to the plant's; the error the learner
            sends back is ``J'^T e``, so the Jacobian decides its descent); ``both``: the sum of
            the two losses.
        refit_every: Trials between refits (``k``).
        refit_steps: Adam steps on the whole buffer per refit.
        refit_rate: Their step size (``beta_1 = 0.9``).
        replay_size: Postures (and probe pairs) each network's buffer keeps, the newest: a trial
            of ``n`` steps adds ``n (1 + probes)`` postures, so 512 hold the last 42 trials of a
            4-step sequence.
        probes: Probes per executed posture, each ``x + delta`` with ``delta`` Gaussian of
            ``probe_scale`` per unit (clipped to the bounds), one plant evaluation each.
        probe_scale: Their standard deviation, articulatory units.

    Learning trials ("Combining configurational and temporal constraints", eq. 13):

    Attributes:
        trials: Most learning trials before refinement; a trial runs one sequence, sequences
            interspersed in turn (trial ``t`` runs sequence ``t mod m``).
        update: ``trial``: the weights change after every trial; ``pass``: after a pass
            through all ``m`` sequences, with the gradients of its trials combined by
            ``pass_gradient``.
        pass_gradient: How a pass combines its ``m`` trials' gradients: ``mean`` (``1/m`` times
            eq. 3's sum), so that ``alpha`` means the same step for one sequence and four, or
            ``sum`` (eq. 3 as written, whose step grows with ``m``). The two differ only by
            ``alpha``'s scale, which the paper does not state.
        optimizer: ``momentum`` (gradient descent with momentum; with ``momentum = 0`` the
            paper's steepest descent, eq. 4) or ``adam``.
        learning_rate: ``alpha`` of eq. (3), or Adam's step size.
        momentum: Momentum coefficient (Adam: ``beta_1``; ``beta_2`` is 0.999).
        lambda_gain: ``kappa`` in the paper's rule ``lambda = kappa * E``: ``lambda``
            proportional to the trial's total configurational error
            ``E = 1/2 sum_i |H_i (y*_i - c(x_i))|^2_Gamma`` (plus the hard constraints on ``x``),
            workspace units squared. 3 was chosen among 0.3, 1 and 3 for trials to tolerance on
            ``cyclic-square`` over 20 seeds. ``lambda`` also weighs the canonical-posture term
            ``gamma sum |x_i - x0|^2``, part of the task's temporal constraint, so that it fades
            with ``lambda`` ("large initial values of lambda and gamma").
        closing_step: Include the closing step ``x_1 - x_n`` of a cyclic sequence in the
            smoothness gradient (eq. 12 itself sums ``i = 2..n`` only; the workbench's
            smoothness metric and ``trajopt`` count it).
        stop_error: Stop learning once every sequence's learning-trial error is within
            ``stop_error * task.tolerance`` (the paper stops when the sequence is performed);
            the recall then adds the model's error fed back through ``beta``.
        patience: Also stop when the largest learning error has not fallen by 1 % for this many
            trials (an unreachable or contradictory task).

    Beyond the paper (:mod:`~methods.sequential_network.learner`, "Phases"; all 0 or
    ``model`` reproduce the paper, :data:`REFINED` is the measured setting):

    Attributes:
        refine_trials: After the stop condition, go on for this many trials with ``lambda``
            decoupled from the error, then settle by the paper's rule.
        lambda_floor: ``lambda = max(kappa E, lambda_floor)`` during refinement.
        multiplier_rate: Gain ``rho`` of the multipliers ``mu_i <- mu_i + rho H_i (y*_i - c(x_i))``
            that shift the targets during refinement and so keep the constraints met while
            ``lambda`` stays up (0: a plain penalty, whose equilibrium misses the targets).
        refine_jacobian: The Jacobian the error is sent back through after the learning phase:
            the frozen ``model``'s, or the ``plant``'s.

    Recall:

    Attributes:
        recall_feedback: What the state units receive when the network runs freely after
            learning: ``target``: the target units' outputs ``c'(x)`` (the paper);
            ``sensed``: the plant's endpoint ``c(x)``.
        warm_start: Continue from the network already on the instance (same plant): keep its
            forward model and weights, reuse plan vectors of sequences it knows by name and draw
            new ones for the others. Otherwise every ``solve`` starts afresh from the seed.
        recall_every: Trials between the free-running recalls recorded in the history beside
            the teacher-forced trials (and once after the last trial, the recall the solution
            returns), so that the convergence curve ends at the row's value, and the row's
            ``iterations_to_tol`` (which counts recalls, the learner's answers) is known to within
            this many trials. Each recall costs about a trial, so 25 keeps their share of the
            solve time small.
    """

    plan_units: int = 6
    hidden_units: int = 4
    plans: Literal["random", "learned"] = "random"
    phase: float | None = None
    radius: float = 0.9
    feedback_gain: float = 0.05
    articulatory_feedback: bool = False
    articulatory_decay: float = 0.5
    start_state: Literal["unit", "periodic"] = "unit"
    init_scale: float = 0.5

    model_hidden_units: int = 4
    model_trials: int = 2000
    model_batch: int = 10
    model_rate: float = 0.3
    model_momentum: float = 0.9
    model_distortion: float = 0.0
    jacobian: Literal["model", "plant"] = "model"
    model_optimizer: Literal["momentum", "adam"] = "momentum"
    model_span: float = 1.0
    model_retries: int = 0
    model_fit_limit: float = 0.5
    model_refit: Literal["none", "values", "derivatives", "both"] = "none"
    refit_every: int = 1
    refit_steps: int = 5
    refit_rate: float = 0.01
    replay_size: int = 512
    probes: int = 2
    probe_scale: float = 0.05

    trials: int = 1500
    update: Literal["trial", "pass"] = "trial"
    pass_gradient: Literal["mean", "sum"] = "mean"
    optimizer: Literal["momentum", "adam"] = "momentum"
    learning_rate: float = 1.0
    momentum: float = 0.9
    lambda_gain: float = 3.0
    closing_step: bool = False
    stop_error: float = 0.2
    patience: int = 500

    refine_trials: int = 0
    lambda_floor: float = 0.0
    multiplier_rate: float = 0.0
    refine_jacobian: Literal["model", "plant"] = "model"

    recall_feedback: Literal["target", "sensed"] = "target"
    warm_start: bool = False
    recall_every: int = 25

    def __post_init__(self) -> None:
        for name in (
            "plan_units",
            "hidden_units",
            "model_hidden_units",
            "model_trials",
            "model_batch",
            "trials",
            "patience",
            "recall_every",
            "refit_every",
            "refit_steps",
            "replay_size",
        ):
            if not isinstance(getattr(self, name), int) or getattr(self, name) < 1:
                raise ValueError(f"{name} must be an integer >= 1, got {getattr(self, name)!r}")
        for name in ("refine_trials", "model_retries", "probes"):
            if not isinstance(getattr(self, name), int) or getattr(self, name) < 0:
                raise ValueError(f"{name} must be an integer >= 0, got {getattr(self, name)!r}")
        _choice("plans", self.plans, ("random", "learned"))
        _choice("jacobian", self.jacobian, ("model", "plant"))
        _choice("refine_jacobian", self.refine_jacobian, ("model", "plant"))
        _choice("model_optimizer", self.model_optimizer, ("momentum", "adam"))
        _choice("model_refit", self.model_refit, ("none", "values", "derivatives", "both"))
        if self.model_refit in ("derivatives", "both") and self.probes == 0:
            raise ValueError(f"model_refit={self.model_refit!r} needs probes >= 1 (the differences it fits)")
        _within("model_span", self.model_span, 0.0, 1.0, closed_high=True)
        _choice("update", self.update, ("trial", "pass"))
        _choice("pass_gradient", self.pass_gradient, ("mean", "sum"))
        _choice("optimizer", self.optimizer, ("momentum", "adam"))
        _choice("recall_feedback", self.recall_feedback, ("target", "sensed"))
        _choice("start_state", self.start_state, ("unit", "periodic"))
        if self.phase is not None and not (math.isfinite(self.phase) and 0 < self.phase < math.pi):
            raise ValueError(f"phase must be in (0, pi) radians or None, got {self.phase}")
        _within("radius", self.radius, 0.0, 1.0, closed_high=True)
        _within("articulatory_decay", self.articulatory_decay, 0.0, 1.0, closed_low=True)
        _within("momentum", self.momentum, 0.0, 1.0, closed_low=True)
        _within("model_momentum", self.model_momentum, 0.0, 1.0, closed_low=True)
        positive = (
            "init_scale",
            "model_rate",
            "learning_rate",
            "stop_error",
            "model_fit_limit",
            "refit_rate",
            "probe_scale",
        )
        for name in positive:
            _within(name, getattr(self, name), 0.0, math.inf)
        nonnegative = (
            "feedback_gain",
            "model_distortion",
            "lambda_gain",
            "lambda_floor",
            "multiplier_rate",
        )
        for name in nonnegative:
            _within(name, getattr(self, name), 0.0, math.inf, closed_low=True)


REFINED: dict[str, object] = dict(
    refine_trials=1000,
    lambda_floor=0.1,
    multiplier_rate=0.02,
    refine_jacobian="plant",
    closing_step=True,
)
"""The refinement beyond the paper as parameter overrides, ``make("sequential-network",
**REFINED)``: learn by the paper's rule to the stop condition (with the closing step in the
gradient), then 1000 trials with ``lambda >= 0.1``, multipliers of gain 0.02 and the plant's
Jacobian, then settle. ``python benchmarks/sequential_network.py --variants`` measures it beside
the paper's rule on ``cyclic-square`` (seeds satisfied, trials to tolerance, smoothness against
``trajopt``'s best-known optimum); benchmarks/README.md holds the last measurement."""


CHECKED_ADAM_MODEL: dict[str, object] = dict(
    model_retries=2, model_fit_limit=0.5, model_optimizer="adam", model_rate=0.01, model_batch=50, hidden_units=8
)
"""What :data:`PLANAR_BASE` and :data:`ROBOT_BASE` share: the identification checked
(re-identified while its normalised error exceeds a half, twice at most) and fitted by Adam at
0.01 on 50 postures a trial, and 8 hidden units."""

PLANAR_BASE: dict[str, object] = dict(
    CHECKED_ADAM_MODEL,
    optimizer="adam",
    learning_rate=0.03,
    update="pass",
    trials=3000,
    model_hidden_units=32,
    refine_trials=1000,
    lambda_floor=0.1,
    multiplier_rate=0.02,
    closing_step=True,
)
"""The setting beyond the paper that the ``learner-models`` study and ``compare``'s second learner
row use on the planar arms, as overrides: identification checked (re-identified while its
normalised error exceeds a half, twice at most), 8 hidden units, Adam at 0.03 updating after each
pass for up to 3000 trials, a 32-unit model identified by Adam, and :data:`REFINED`'s refinement
through the learner's own Jacobian (not the plant's). Chosen on 4 seeds of ``cyclic-square`` and
``four-squares`` before the study ran (studies/learner_models.py)."""

ROBOT_BASE: dict[str, object] = dict(
    CHECKED_ADAM_MODEL,
    optimizer="adam",
    learning_rate=0.01,
    trials=6000,
    patience=1500,
    model_hidden_units=64,
    model_trials=4000,
    model_span=0.25,
)
"""The same for the robot arms (``compare-robots``' second learner row): a 64-unit model
identified by Adam on postures within a quarter of each joint's range about its centre (over the
whole box, 4 pi a joint on the UR5, a 64-unit model's normalised error stays at 0.85-0.91), 8
hidden units, Adam at 0.01 for up to 6000 trials. Chosen on 2-3 seeds of
the three robot tasks before the study ran."""

LEARNED_MODEL: dict[str, object] = dict(
    model_refit="both", refit_every=4, refit_steps=5, refit_rate=0.01, replay_size=512, probes=2, probe_scale=0.05
)
"""The forward model learned on the learner's own experience (values and derivatives), added to a
base: ``both`` in the ``learner-models`` study (docs/methods.md gives its measurements)."""

DENSE_LEARNED_MODEL: dict[str, object] = dict(LEARNED_MODEL, probes=4, refit_every=1)
""":data:`LEARNED_MODEL` with twice the probes and a refit after every trial: ``both-dense`` in
``learner-models``, run on the planar arms only (4.8-6 times ``both``'s seconds there), where it
brings ``cyclic-square`` within 1.2 of the optimum."""


PAPER: dict[str, object] = dict(
    plan_units=6,
    hidden_units=4,
    model_hidden_units=4,
    plans="random",
    optimizer="momentum",
    momentum=0.0,
    update="pass",
    model_trials=2000,
    model_batch=1,
    model_momentum=0.0,
    jacobian="model",
    model_optimizer="momentum",
    model_span=1.0,
    model_retries=0,
    model_refit="none",
    recall_feedback="target",
    articulatory_feedback=False,
    closing_step=False,
    refine_trials=0,
    lambda_floor=0.0,
    multiplier_rate=0.0,
    refine_jacobian="model",
)
"""What the paper states, as parameter overrides (``make("sequential-network", **PAPER)``);
every other parameter is unstated and keeps the value :data:`SOURCES` calls ours. The defaults
differ from it where :data:`SOURCES` says why."""

SOURCES: dict[str, str] = {
    "plan_units": "paper: 'The networks have six plan units' (Simulations)",
    "hidden_units": "paper: 'four hidden units in both the model subnetwork and the sequential subnetwork'",
    "model_hidden_units": "paper: as hidden_units",
    "plans": "paper: 'plan vectors were simply particular random vectors, one for each sequence' "
    "(learned: Figs. 16-17)",
    "optimizer": "paper: 'the steepest descent learning rule shown in Equation 4 is assumed'",
    "momentum": "ours (default 0.9): the paper states steepest descent (PAPER: 0); with 0.9 cyclic-square's "
    "trials to tolerance fall to the paper's order (77)",
    "update": "ours (default trial): the paper updates after 'an entire pass through the set of sequences' "
    "(PAPER: pass); for one sequence the two are the same",
    "pass_gradient": "ours (mean): eq. 3 sums a pass's gradients; the mean is the same rule with alpha / m, "
    "so that one alpha serves tasks of one and of four sequences (issue 28); alpha is unstated either way",
    "model_trials": "paper: 'After approximately 2000 trials for each network'",
    "model_batch": "ours (default 10): the paper's trial is one posture (PAPER: 1); 10 gives a model good "
    "enough for the defaults' feedback gain",
    "model_momentum": "ours (default 0.9): the paper states steepest descent throughout (PAPER: 0)",
    "model_rate": "ours: the paper gives no learning rate",
    "jacobian": "paper: the error is propagated through the model's Jacobian transpose (eq. 8)",
    "model_optimizer": "paper: 'the steepest descent learning rule' throughout (adam: ours, a better-conditioned fit)",
    "model_span": "paper: 'random activation patterns x for the articulatory units (chosen from a uniform "
    "distribution)' over the whole box (below 1: ours, babbling about the rest posture)",
    "model_retries": "paper: the model is learned once ('the average discrepancy was judged to be sufficiently "
    "small'); re-identification is ours",
    "model_fit_limit": "ours: the paper judges the discrepancy without a number",
    "model_refit": "paper: 'the weights in the path from the articulatory units to the target units were fixed' "
    "(none); values and derivatives: ours, after Jordan and Rumelhart (1992) and Sobolev training",
    "refit_every": "ours: as model_refit",
    "refit_steps": "ours: as model_refit",
    "refit_rate": "ours: as model_refit",
    "replay_size": "ours: as model_refit",
    "probes": "ours: as model_refit",
    "probe_scale": "ours: as model_refit",
    "recall_feedback": "paper: 'the target values were fed back through the recurrent links' (target units in recall)",
    "articulatory_feedback": "paper: only Figs. 16-17 used articulatory feedback (footnote 21)",
    "articulatory_decay": "ours: footnote 21 says 'first-order linear filter' without its constant",
    "closing_step": "paper: eq. 12 sums i = 2..n (no closing step)",
    "refine_trials": "ours: no refinement phase in the paper (0 reproduces it)",
    "lambda_floor": "ours: as refine_trials",
    "multiplier_rate": "ours: as refine_trials",
    "refine_jacobian": "ours: as refine_trials",
    "phase": "ours: the paper gives no phase angle; one period per cyclic sequence",
    "radius": "ours: the paper gives no modulus of mu +- i xi",
    "feedback_gain": "ours: the paper gives no beta",
    "start_state": "ours (default unit, the paper's '<0, 1>'): periodic starts each cyclic trial on the state's "
    "periodic orbit, so that decaying oscillators learn the cycle they run on in recall "
    "rather than a transient (issue 16; the attractor study, Figs. 14-15)",
    "init_scale": "ours: the paper gives no initial weight range ('small random values' for learned plans)",
    "model_distortion": "paper: 0 except 'Inaccuracies in the model' (0.5 of the weights' power)",
    "trials": "ours: the paper reports trials to solution (77), not a cap",
    "learning_rate": "ours: the paper gives no alpha; the reproduction calibrates one on line-a for every paper "
    "study (studies/_protocol.py)",
    "lambda_gain": "ours: the paper makes lambda proportional to the error without its constant",
    "stop_error": "ours: the paper stops when the sequence is performed, without a threshold",
    "patience": "ours: the paper does not stop a run that stalls",
    "warm_start": "paper: Fig. 10 continues from the network that learned Fig. 8 (a study option)",
    "recall_every": "ours: what the workbench records, not how the network learns",
}
"""Per parameter, ``paper: <where it says so>`` or ``ours: <why>``; a test holds every parameter
to a source and :data:`PAPER` to the ones that are the paper's."""


def _choice(name: str, value: str, choices: tuple[str, ...]) -> None:
    if value not in choices:
        raise ValueError(f"{name} must be one of {', '.join(choices)}, got {value!r}")


def _within(
    name: str, value: float, low: float, high: float, closed_low: bool = False, closed_high: bool = False
) -> None:
    """Raise ValueError unless ``value`` is a finite number in the interval from ``low`` to
    ``high`` (each end open or closed)."""
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
    ok = ok and (value >= low if closed_low else value > low)
    ok = ok and (value <= high if closed_high else value < high)
    if not ok:
        left, right = "[" if closed_low else "(", "]" if closed_high else ")"
        raise ValueError(f"{name} must be in {left}{low}, {high}{right}, got {value!r}")
