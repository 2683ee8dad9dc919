"""Running: one row, then a whole study.

Holds the runner (:mod:`.runner`: one method on one task and seed, measured, as one row), the
study grid (:mod:`.study`), the process pool and its optional Dask form (:mod:`.pool`), the
study runner that fills a results folder (:mod:`.study_runner`), its progress line
(:mod:`.progress`), and the study catalogue (:mod:`.catalogue`), which finds every study through
the entry-point group ``workbench.studies``.

May import: the store, the method interface, measurement, the task model and below; never the
reports, which sit above: the study runner hands its folder to the report writer its caller gives
(docs/design.md, "Floors").
"""
