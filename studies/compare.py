"""``compare``: every registered method on every standard task, 10 seeds: the main job."""

from workbench.standard_tasks import standard_task_names
from workbench.study import Study

STUDY = Study(
    name="compare",
    description="every registered method on every standard task, 10 seeds",
    tasks=tuple(standard_task_names()),
    seeds=10,
    time_limit=120.0,
)
