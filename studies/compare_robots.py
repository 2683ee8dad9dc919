"""``compare-robots``: every registered method on the robot tasks (the Panda and the UR5 in 3-D),
10 seeds, with the parameters these arms need as overrides of the methods' defaults (docs/studies.md,
"compare-robots").

The overrides, each for a reason measured on these tasks (the paper's arms keep the defaults):

- ``jacobian-transpose``: ``alpha = 0.1``, the line search's first trial step (articulatory units
  squared per metre squared). One UR5 unit is 2 pi rad, so at the centre ``lambda_max(J^T J)`` is
  33 (the Panda's 5.7) and the default first trial ``alpha = 1`` leaps to the joint limits, where
  the projected descent stalls (ur5-square's seed 0 ends 0.40 m away); 0.1 satisfies every task,
  and the rule doubles the step after each accepted one.
- ``trajopt``: 50 starts. Its corner starts hold joints at their limits, on the UR5 at +-2 pi,
  and 20 of them left ur5-square at 0.15 to 2.3 on 3 of 10 seeds against the 0.0150 of the others;
  50 bring those to 0.0150-0.0164 (the default 8 left panda-circle at 0.0261 against 0.0255).
- ``sequential-network``: a forward model of 64 hidden units identified over 20000 trials of 50
  postures at rate 1 (the default 4 units leave its RMS error at 0.53 m over the Panda's joint
  box; these reach 0.18-0.19 m), and Adam at 0.01 for up to 6000 trials with a patience of 1500:
  the default momentum at rate 1 saturates the network on these arms within 500 trials.
"""

from methods.sequential_network.params import LEARNED_MODEL, ROBOT_BASE
from workbench.model.standard_tasks import robot_task_names
from workbench.running.study import MethodSpec, Study

LEARNER_VARIANT = MethodSpec(
    "sequential-network", dict(ROBOT_BASE, **LEARNED_MODEL), "sequential-network[robot-base+learned-model]"
)
"""The learner a second time, beside the paper's frozen model at the overrides above: the best
variant of ``learner-models`` that uses no analytic Jacobian (methods/sequential_network/params.py,
``ROBOT_BASE`` and ``LEARNED_MODEL``). Its batch of 10 seeds on ``panda-circle`` (6000 trials with
probes and refits) took 390 s beside another run, so the study's row time limit is 1800 s (it
was 600)."""

STUDY = Study(
    name="compare-robots",
    description="every registered method on the robot tasks (Panda, UR5; 3-D position targets), 10 seeds",
    tasks=tuple(robot_task_names()),
    overrides={
        "jacobian-transpose": {"alpha": 0.1},
        "trajopt": {"starts": 50},
        "sequential-network": {
            "model_hidden_units": 64,
            "model_trials": 20000,
            "model_batch": 50,
            "model_rate": 1.0,
            "optimizer": "adam",
            "learning_rate": 0.01,
            "trials": 6000,
            "patience": 1500,
        },
    },
    variants={"sequential-network": (LEARNER_VARIANT,)},
    seeds=10,
    time_limit=1800.0,
)
