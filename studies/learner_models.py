"""``learner-models``: the sequential-network learner's forward model, ablated (issue 27).

Six variants of what the learner does with its model, on two planar and three robot tasks, 10
seeds, beside ``trajopt`` (the reference optimum of the smoothness ratio):

- ``frozen``: identified once, then frozen (the paper's procedure);
- ``values``: learned on its own experience too: the executed postures, the plant's outputs for
  them and two probes of each, in a replay buffer it refits every 4 trials (Jordan and
  Rumelhart 1992);
- ``derivatives``: its directional derivatives fitted to the probes' finite differences
  (derivative matching, "Sobolev" training), no value term;
- ``both``: the two losses summed;
- ``both-dense``, on the planar arms only: ``both`` with 4 probes a posture and a refit after
  every trial (4.8-6 times ``both``'s seconds there; not run on the robots);
- ``oracle``: the plant's Jacobian instead of the model's, in every phase: no model error in the
  descent (the model's values still feed the state units in recall); what the learner reaches
  when its model's Jacobian is exact.

Every variant shares its plant family's base setting (``PLANAR_BASE``, ``ROBOT_BASE`` in
methods/sequential_network/params.py), which is not the paper's (the paper's
preset, 4 model units and the whole joint box, fails on the robots: docs/methods.md). The
identification is checked in all of them (``model_retries = 2`` at ``model_fit_limit = 0.5``:
a model whose held-out normalised value error exceeds a half is identified again from a fresh
stream). Each base was chosen on 2-4 seeds of its tasks before this study was run, never on its
rows:

- planar (``cyclic-square``, ``four-squares``): 8 hidden units, Adam at 0.03 updating after each
  pass, up to 3000 trials, a 32-unit model identified by Adam; the refinement of ``REFINED``
  (1000 trials with ``lambda >= 0.1`` and multipliers) through the learner's own Jacobian;
- robots (``panda-circle``, ``ur5-square``, ``panda-pick-place``): 8 hidden units, Adam at 0.01
  for up to 6000 trials (patience 1500), a 64-unit model identified by Adam on postures within a
  quarter of each joint's range about its centre (``model_span = 0.25``: over the whole box of
  the UR5, 4 pi per joint, a 64-unit model's normalised error stays at 0.85-0.91, 3.4 on some seeds).

The rows carry each network's model diagnostics and plant evaluations in ``info``; summary.md
tabulates them per variant and the ``evaluations`` figure plots the smoothness ratio against them.
"""

from methods.sequential_network.params import DENSE_LEARNED_MODEL, LEARNED_MODEL, PLANAR_BASE, ROBOT_BASE
from workbench.running.study import MethodSpec, Study

PLANAR = ("cyclic-square", "four-squares")
ROBOTS = ("panda-circle", "ur5-square", "panda-pick-place")

REFIT = {key: value for key, value in LEARNED_MODEL.items() if key != "model_refit"}
"""How the model learns on the learner's experience, in the variants that do."""

VARIANTS: dict[str, dict[str, object]] = {
    "frozen": {},
    "values": dict(REFIT, model_refit="values"),
    "derivatives": dict(REFIT, model_refit="derivatives"),
    "both": dict(REFIT, model_refit="both"),
    "oracle": dict(jacobian="plant"),
}
"""The variants by label, as overrides of each base."""


def _specs() -> tuple[MethodSpec, ...]:
    """Per variant a spec for each plant family, one label; then trajopt (50 starts on the robots,
    as compare-robots gives it)."""
    specs = []
    for label, overrides in VARIANTS.items():
        specs.append(MethodSpec("sequential-network", dict(PLANAR_BASE, **overrides), label, PLANAR))
        specs.append(MethodSpec("sequential-network", dict(ROBOT_BASE, **overrides), label, ROBOTS))
    specs.append(MethodSpec("sequential-network", dict(PLANAR_BASE, **DENSE_LEARNED_MODEL), "both-dense", PLANAR))
    specs.append(MethodSpec("trajopt", {}, "trajopt", PLANAR))
    specs.append(MethodSpec("trajopt", {"starts": 50}, "trajopt", ROBOTS))
    return tuple(specs)


STUDY = Study(
    name="learner-models",
    description="the learner's forward model ablated: frozen, refitted on values, derivatives, both, "
    "both-dense (planar), the plant's Jacobian (oracle); beside trajopt, 10 seeds",
    tasks=PLANAR + ROBOTS,
    methods=_specs(),
    seeds=10,
    figures=("comparison", "evaluations"),
    time_limit=1800.0,
)
