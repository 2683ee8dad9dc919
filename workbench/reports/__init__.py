"""Reports: summaries, standings and figures, and the paper's verdict machinery.

Holds the leaderboard and the per-task standings (:mod:`.standings`), ``summary.md``
(:mod:`.summary`), the figures (:mod:`.figures`, :mod:`.plotting`), and the reproduction of the
paper's simulations (:mod:`.reproduction`: its studies, findings and verdicts). Everything a
report shows is read from the results folder (:mod:`workbench.store`).

May import: running, the store and everything below.
"""
