"""An independent NumPy re-implementation of the sequential network learning Fig. 9's cycle.

Issue 28, item 4 ("the slow learning explained"): the workbench's steepest-descent learner
(``sequential-network`` under ``PAPER``) needs a median of about 210 trials to learn
``cyclic-square`` at ``alpha = 3``, where the paper reports trial 77 and a NumPy prototype of
eq. (13) took about 118. This script is such a prototype, written from the paper (Jordan 1988,
"Sequential networks", eqs. 3-4, 9-13, "Simulations"), not from ``methods/sequential_network``;
the workbench supplies only the task and the plant ``c(x)`` (the environment) and, for the
"ours" rows, the learner itself.

The prototype (:class:`Prototype`, :func:`learn`):

- plan units ``p``: 6, uniform in [-1, 1], fixed (one random plan per sequence);
- state units ``s``: 2, ``s_{i+1} = r R(phi) s_i + beta y*_i`` (teacher forcing), ``s_1 = <0, 1>``,
  ``phi = 2 pi / 4``; the prototype's ``r = 1`` (no decay) and ``beta = 1``;
- hidden units: 4 logistic, ``h = sigma(W_h <p | s> + b_h)``;
- articulatory units: 6, ``x = (1 - e^-a) / (1 + e^-a) = tanh(a / 2)``, ``a = W_x h + b_x``;
- weights uniform in [-0.5, 0.5], biases 0;
- forward model ``c'``: 4 logistic hidden units, linear target units, fitted by full-batch
  gradient descent with momentum to 2000 babbling postures uniform in the box (eq. 9), then
  frozen; or the plant's own Jacobian (``jacobian="plant"``);
- a trial: the teacher-forced pass, ``E = 1/2 sum_i |y*_i - c(x_i)|^2`` on the plant,
  ``lambda = kappa E`` (``kappa = 3``), ``I = 1/2 sum_i |x_i - x_{i-1}|^2`` with the closing step
  ``x_1 - x_n``, ``dJ/dx_i = -J'(x_i)^T (y*_i - c(x_i)) + lambda dI/dx_i`` (eq. 13), backpropagated
  into the weights with the states fixed, and a steepest-descent step ``w -= alpha dJ/dw``
  (eq. 4, no momentum);
- trials to tolerance: the first trial whose largest step error ``|y*_i - c(x_i)|`` is within the
  task's tolerance (0.01), as ``studies/_paper.py``'s ``trials_to_tolerance``.

Run ``PYTHONPATH=. python benchmarks/fig9_reimplementation.py [--seeds N] [--quick]``; the
report is benchmarks/fig9_reimplementation.md.
"""

from __future__ import annotations

import argparse
import functools
import math
import time
from dataclasses import dataclass

import numpy as np

from workbench.model.standard_tasks import load_task
from workbench.model.task import Task

ALPHA = 3.0
"""The calibrated learning rate every paper study uses."""

TRIALS = 1500
"""The trial cap (the learner's default ``trials``)."""


def sigma(z: np.ndarray) -> np.ndarray:
    """The logistic function."""
    return 1.0 / (1.0 + np.exp(-z))


@dataclass(frozen=True)
class Prototype:
    """The prototype's choices; each field a component the comparison table switches.

    Attributes:
        radius: Modulus of the state rotation (1: no decay; the learner's default 0.9).
        beta: Gain of the fed-back targets (the learner's default 0.05).
        closing: Whether the closing step ``x_1 - x_n`` is in the smoothness term.
        jacobian: ``model`` (the identified forward model's) or ``plant``.
        model: ``batch``: full-batch descent with momentum on the 2000 samples (the prototype);
            ``sgd``: one sample per step, rate 0.3, no momentum, 2000 steps (the learner's
            ``PAPER`` identification, reimplemented).
        model_steps: Full-batch descent steps of ``batch`` identification.
        init_scale: Weights uniform in ``[-init_scale, init_scale]``.
        error: ``sum`` (``E`` and ``I`` summed over steps) or ``mean`` (divided by ``n``).
        lambda_gain: ``kappa`` of ``lambda = kappa E``.
        alpha: The steepest-descent learning rate.
    """

    radius: float = 1.0
    beta: float = 1.0
    closing: bool = True
    jacobian: str = "model"
    model: str = "batch"
    model_steps: int = 3000
    init_scale: float = 0.5
    error: str = "sum"
    lambda_gain: float = 3.0
    alpha: float = ALPHA


# --- the forward model (eq. 9) -------------------------------------------------------------


@dataclass
class Model:
    """``c'(x) = V_y sigma(V_h x + c_h) + c_y``: 4 logistic hidden units, linear target units."""

    V_h: np.ndarray  # (M, D)
    c_h: np.ndarray  # (M,)
    V_y: np.ndarray  # (K, M)
    c_y: np.ndarray  # (K,)

    def __call__(self, x: np.ndarray) -> np.ndarray:
        return sigma(x @ self.V_h.T + self.c_h) @ self.V_y.T + self.c_y

    def jacobian(self, x: np.ndarray) -> np.ndarray:
        """``dc'/dx`` at ``x`` (N, D): (N, K, D)."""
        g = sigma(x @ self.V_h.T + self.c_h)  # (N, M)
        return np.einsum("km,nm,md->nkd", self.V_y, g * (1 - g), self.V_h)


def identify(plant, rng: np.random.Generator, proto: Prototype, samples: int = 2000, hidden: int = 4) -> Model:
    """Fit ``c'`` to ``samples`` babbling postures uniform in the articulatory box (eq. 9)."""
    D, K = plant.dof, plant.target_dim
    X = rng.uniform(plant.lower, plant.upper, (samples, D))
    Y = plant.fk(X)
    m = Model(rng.uniform(-0.5, 0.5, (hidden, D)), np.zeros(hidden), rng.uniform(-0.5, 0.5, (K, hidden)), np.zeros(K))
    names = ("V_h", "c_h", "V_y", "c_y")

    def grads(x, y):
        g = sigma(x @ m.V_h.T + m.c_h)
        e = (g @ m.V_y.T + m.c_y - y) / len(x)  # dE_m/dy', E_m the batch mean of 1/2 |y' - y|^2
        dg = (e @ m.V_y) * g * (1 - g)
        return {"V_h": dg.T @ x, "c_h": dg.sum(0), "V_y": e.T @ g, "c_y": e.sum(0)}

    if proto.model == "sgd":  # one posture a step, rate 0.3, no momentum
        for n in range(samples):
            for k, v in grads(X[n : n + 1], Y[n : n + 1]).items():
                setattr(m, k, getattr(m, k) - 0.3 * v)
        return m
    velocity = {k: 0.0 for k in names}
    for _ in range(proto.model_steps):  # full batch, rate 1, momentum 0.9
        for k, v in grads(X, Y).items():
            velocity[k] = 0.9 * velocity[k] - 1.0 * v
            setattr(m, k, getattr(m, k) + velocity[k])
    return m


# --- the sequential network ----------------------------------------------------------------


@dataclass
class Net:
    """Plan (P,), ``W_h`` (H, P + S), ``b_h`` (H,), ``W_x`` (D, H), ``b_x`` (D,)."""

    plan: np.ndarray
    W_h: np.ndarray
    b_h: np.ndarray
    W_x: np.ndarray
    b_x: np.ndarray

    def forward(self, s: np.ndarray):
        """At states ``s`` (n, S): inputs ``q`` (n, P + S), hidden ``h``, net inputs ``a``, ``x``."""
        q = np.concatenate([np.broadcast_to(self.plan, (len(s), len(self.plan))), s], axis=1)
        h = sigma(q @ self.W_h.T + self.b_h)
        a = h @ self.W_x.T + self.b_x
        return q, h, a, np.tanh(a / 2)

    def backprop(self, q, h, a, dJ_dx):
        """``dJ/dw`` for ``dJ/dx_i`` (n, D) with the inputs ``q`` held fixed."""
        t = np.tanh(a / 2)
        da = dJ_dx * (1 - t * t) / 2
        dh = (da @ self.W_x) * h * (1 - h)
        return {"W_h": dh.T @ q, "b_h": dh.sum(0), "W_x": da.T @ h, "b_x": da.sum(0)}


def new_net(rng: np.random.Generator, proto: Prototype, P: int = 6, S: int = 2, H: int = 4, D: int = 6) -> Net:
    u = proto.init_scale
    plan = rng.uniform(-1, 1, P)
    return Net(plan, rng.uniform(-u, u, (H, P + S)), np.zeros(H), rng.uniform(-u, u, (D, H)), np.zeros(D))


def forced_states(targets: np.ndarray, proto: Prototype) -> np.ndarray:
    """Teacher-forced states ``s_1 .. s_n`` (n, 2): ``s_1 = <0, 1>``, ``s_{i+1} = r R s_i + beta y*_i``
    with ``R = [[cos, sin], [-sin, cos]]`` (Fig. 3's ``mu``, ``xi``, ``-xi``), phase 2 pi / n."""
    phi = 2 * math.pi / len(targets)
    A = proto.radius * np.array([[math.cos(phi), math.sin(phi)], [-math.sin(phi), math.cos(phi)]])
    s, states = np.array([0.0, 1.0]), []
    for y in targets:
        states.append(s)
        s = A @ s + proto.beta * y
    return np.array(states)


def smoothness_gradient(x: np.ndarray, closing: bool) -> np.ndarray:
    """``dI/dx_i`` for ``I = 1/2 sum |x_i - x_{i-1}|^2`` (i = 2..n, and the closing step)."""
    d = np.diff(x, axis=0)  # d_k = x_{k+1} - x_k
    if closing:
        d = np.vstack([d, x[:1] - x[-1:]])
        return -d + np.roll(d, 1, axis=0)
    g = np.zeros_like(x)
    g[:-1] -= d
    g[1:] += d
    return g


def objective_gradient(net, states, targets, y, jac, proto):
    """One trial's ``dJ/dw`` (eq. 13) and ``E``, ``lambda``, given the plant's outputs ``y`` (n, K)
    and the Jacobian ``jac`` (n, K, D) the error goes back through."""
    q, h, a, x = net.forward(states)
    r = targets - y
    scale = 1.0 if proto.error == "sum" else 1.0 / len(targets)
    E = 0.5 * scale * np.sum(r * r)
    lam = proto.lambda_gain * E
    dJ_dx = scale * (-np.einsum("nkd,nk->nd", jac, r) + lam * smoothness_gradient(x, proto.closing))
    return net.backprop(q, h, a, dJ_dx), E, lam


@functools.cache
def identified(task: Task, seed: int, model: str, steps: int) -> Model:
    """The forward model of seed ``seed`` (its own stream, so that every row shares it)."""
    proto = Prototype(model=model, model_steps=steps)
    return identify(task.plant, np.random.default_rng([seed, 0]), proto)


def learn(task: Task, seed: int, proto: Prototype, trials: int = TRIALS) -> float:
    """Trials to tolerance of one seed (NaN if never within ``trials``)."""
    plant = task.plant
    model = identified(task, seed, proto.model, proto.model_steps) if proto.jacobian == "model" else None
    net = new_net(np.random.default_rng([seed, 1]), proto, D=plant.dof)
    targets = np.stack([step.lower for step in task.sequences[0].steps])
    states = forced_states(targets, proto)
    for t in range(1, trials + 1):
        x = net.forward(states)[3]
        y = plant.fk(x)
        if np.max(np.linalg.norm(targets - y, axis=1)) <= task.tolerance:
            return float(t)
        jac = plant.jacobian(x) if model is None else model.jacobian(x)
        g, _, _ = objective_gradient(net, states, targets, y, jac, proto)
        for k, v in g.items():
            setattr(net, k, getattr(net, k) - proto.alpha * v)
        if not np.all(np.isfinite(net.W_x)):
            return float("nan")
    return float("nan")


# --- measurement ---------------------------------------------------------------------------


def summary(trials: np.ndarray) -> str:
    """``median [q1, q3]  share reached``, quartiles interpolated as numpy's default; a seed that
    never reached tolerance ranks as the slowest (counted as ``TRIALS + 1``, shown ``>1500``)."""
    t = np.where(np.isfinite(trials), trials, TRIALS + 1)
    q1, med, q3 = np.percentile(t, [25, 50, 75])
    f = lambda v: f">{TRIALS}" if v > TRIALS else f"{v:.0f}"  # noqa: E731
    return f"{f(med):>5} [{f(q1)}, {f(q3)}]  {np.isfinite(trials).mean():4.0%}"


def ours(task: Task, seeds: list[int], **overrides) -> tuple[np.ndarray, dict]:
    """Trials to tolerance of the workbench's learner under PAPER at alpha 3 with ``overrides``."""
    from methods.sequential_network.params import PAPER
    from studies._paper import trials_to_tolerance
    from workbench.interface.registry import make

    method = make("sequential-network", **(PAPER | {"learning_rate": ALPHA, "trials": TRIALS} | overrides))
    solutions = method.solve_many(task, seeds)
    jac = np.array([s.info["model_jacobian_error_task"] for s in solutions], dtype=float)
    return np.array([trials_to_tolerance(task, s) for s in solutions]), {"jacobian_error_task": np.median(jac)}


_PROTOTYPE_STATE = {"radius": 1.0, "closing_step": True, "feedback_gain": 1.0}

OUR_ROWS: list[tuple[str, dict]] = [
    ("ours: PAPER, alpha 3", {}),
    ("+ radius 1.0 (no decay)", {"radius": 1.0}),
    ("+ closing_step=True", {"closing_step": True}),
    ("+ feedback_gain 1.0", {"feedback_gain": 1.0}),
    ("+ model_batch 10", {"model_batch": 10}),
    ("+ model adam (rate 0.01, batch 50)", {"model_optimizer": "adam", "model_rate": 0.01, "model_batch": 50}),
    ("+ jacobian='plant'", {"jacobian": "plant"}),
    ("+ lambda_gain 0.3", {"lambda_gain": 0.3}),
    ("+ lambda_gain 0 (no smoothness)", {"lambda_gain": 0.0}),
    ("+ radius 1, closing, beta 1", _PROTOTYPE_STATE),
    (
        "+ radius 1, closing, beta 1, adam model",
        _PROTOTYPE_STATE | {"model_optimizer": "adam", "model_rate": 0.01, "model_batch": 50},
    ),
    ("+ radius 1, closing, beta 1, jacobian plant", _PROTOTYPE_STATE | {"jacobian": "plant"}),
    ("+ radius 1, closing, beta 1, lambda_gain 0.3", _PROTOTYPE_STATE | {"lambda_gain": 0.3}),
    ("+ radius 1, lambda_gain 0.3", {"radius": 1.0, "lambda_gain": 0.3}),
]
"""From our learner under PAPER at alpha 3: the prototype's components one at a time, then
together (``init_scale`` 0.5, the plan range [-1, 1], ``E`` a sum over steps and ``lambda = 3 E``
are already the same in both; ``lambda_gain`` rows probe the smoothness weight)."""

_OURS = {"radius": 0.9, "beta": 0.05, "closing": False}

PROTO_ROWS: list[tuple[str, Prototype]] = [
    ("prototype", Prototype()),
    ("- radius 0.9", Prototype(radius=0.9)),
    ("- no closing step", Prototype(closing=False)),
    ("- beta 0.05", Prototype(beta=0.05)),
    ("- our identification (SGD, 1 sample)", Prototype(model="sgd")),
    ("- jacobian plant", Prototype(jacobian="plant")),
    ("- E a mean over steps", Prototype(error="mean")),
    ("- lambda_gain 0.3", Prototype(lambda_gain=0.3)),
    ("- lambda_gain 0 (no smoothness)", Prototype(lambda_gain=0.0)),
    ("- jacobian plant, lambda_gain 0.3", Prototype(jacobian="plant", lambda_gain=0.3)),
    ("- radius 0.9, beta 0.05, no closing", Prototype(**_OURS)),
    ("- all of ours (+ SGD model)", Prototype(**_OURS, model="sgd")),
    ("- all of ours, jacobian plant", Prototype(**_OURS, jacobian="plant")),
]
"""The prototype with one component switched to our learner's choice at a time, then together."""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=20, help="seeds 0..N-1 (default 20)")
    parser.add_argument("--quick", action="store_true", help="5 seeds, a smoke run")
    args = parser.parse_args()
    seeds = list(range(5 if args.quick else args.seeds))
    task = load_task("cyclic-square")
    print(f"cyclic-square, alpha {ALPHA}, seeds 0..{len(seeds) - 1}, cap {TRIALS} trials")
    print("trials to tolerance: median [IQR]  share reached\n")
    print("the prototype, one component at a time switched to ours:")
    for name, proto in PROTO_ROWS:
        start = time.time()
        trials = np.array([learn(task, seed, proto) for seed in seeds])
        print(f"  {name:<42} {summary(trials)}   ({time.time() - start:.0f} s)", flush=True)
    print("\nour learner (PAPER, alpha 3), one component at a time switched to the prototype's:")
    for name, overrides in OUR_ROWS:
        start = time.time()
        trials, info = ours(task, seeds, **overrides)
        jac = info["jacobian_error_task"]
        print(f"  {name:<42} {summary(trials)}   model J error {jac:.2f}  ({time.time() - start:.0f} s)", flush=True)


if __name__ == "__main__":
    main()
