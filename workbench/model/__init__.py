"""The task model: what a task is, and every constraint kind a task may hold.

Holds the plants ``y = c(x)`` (:mod:`.plants`; their protocol and capabilities come from
:mod:`robots.plant`), the configurational constraints of one step (:mod:`.constraints`),
articulatory functions for hard constraints and optimality criteria (:mod:`.functions`), the
temporal constraint (:mod:`.temporal`), the task and its sequences (:mod:`.task`), task files
(:mod:`.taskfile`) and the standard and robot tasks shipped in ``tasks/``
(:mod:`.standard_tasks`).

May import: :mod:`robots`, :mod:`workbench.errors`, :mod:`workbench.files`. Nothing here knows
methods, measurement or studies.
"""
