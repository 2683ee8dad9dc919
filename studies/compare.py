"""``compare``: every registered method on every standard task, 10 seeds: the main job."""

from methods.sequential_network.params import LEARNED_MODEL, PLANAR_BASE
from workbench.model.standard_tasks import standard_task_names
from workbench.running.study import MethodSpec, Study

LEARNER_VARIANT = MethodSpec(
    "sequential-network", dict(PLANAR_BASE, **LEARNED_MODEL), "sequential-network[planar-base+learned-model]"
)
"""The learner a second time, beside the paper's frozen model (its defaults): the best variant of
``learner-models`` that uses no analytic Jacobian, its model learned on its own experience. Its
batch of 10 seeds on ``four-squares`` takes about 50 s on a quiet core (up to 4000 trials with
refits), so the study's row time limit is 300 s (it was 120)."""

STUDY = Study(
    name="compare",
    description="every registered method on every standard task, 10 seeds",
    tasks=tuple(standard_task_names()),
    variants={"sequential-network": (LEARNER_VARIANT,)},
    seeds=10,
    time_limit=300.0,
)
