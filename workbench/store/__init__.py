"""The results store: what a row is, and how a study's rows and records are kept.

Holds the result columns (:mod:`.columns`), the transactional SQLite store and its CSV exports
(:mod:`.results_io`, :mod:`.csv_tables`), the run's machine and versions (:mod:`.provenance`),
and what a folder's reports need of each task (:mod:`.task_records`) and of each method label
(:mod:`.method_records`: which are controls), written into the folder so that reports are
functions of the folder alone.

May import: the task model and below. Nothing here computes a row.
"""
