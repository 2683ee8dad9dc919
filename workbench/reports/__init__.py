"""Reports: summaries, standings, profiles and figures of a grid study's folder.

Holds the leaderboard and the per-task standings (:mod:`.standings`), performance profiles and
accuracy at several tolerances (:mod:`.profiles`), ``summary.md`` (:mod:`.summary`) and the
figures (:mod:`.figures`, :mod:`.plotting`). Everything a report shows is read from the results
folder (:mod:`workbench.store`). The paper's reproduction, on the same floor, is
:mod:`workbench.paper`.

May import: running, the store and everything below.
"""
