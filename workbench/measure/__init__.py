"""Measurement: what a method returns and the one way every method's result is measured.

Holds the :class:`~.solution.Solution` a method returns and the history records it passed
through (:mod:`.solution`, :mod:`.history`), the residuals of a step's constraints
(:mod:`.residuals`), and the metrics (:mod:`.metrics`: constraint error, smoothness, drift,
convergence), computed the same way for all methods.

May import: the task model (:mod:`workbench.model`) and below. Nothing here knows how a method
is built or run.
"""
