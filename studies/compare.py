"""``compare``: every registered method on every standard task, 10 seeds: the main job."""

from methods.sequential_network.params import LEARNED_MODEL, PLANAR_BASE
from workbench.standard_tasks import standard_task_names
from workbench.study import MethodSpec, Study

LEARNER_VARIANT = MethodSpec(
    "sequential-network", dict(PLANAR_BASE, **LEARNED_MODEL), "sequential-network[model_refit=both]"
)
"""The learner a second time, beside the paper's frozen model (its defaults): the best variant of
``learner-models`` that uses no analytic Jacobian, its model learned on its own experience."""

STUDY = Study(
    name="compare",
    description="every registered method on every standard task, 10 seeds",
    tasks=tuple(standard_task_names()),
    variants={"sequential-network": (LEARNER_VARIANT,)},
    seeds=10,
    time_limit=120.0,
)
