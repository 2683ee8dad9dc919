"""The method interface: the contract a method implements and the registry that finds it.

Holds :class:`~.method.Method` (``solve(task, seed) -> Solution``) with its declared known
failures (:mod:`.method`), the base class of per-step methods (:mod:`.stepwise`), parameters and
their checks (:mod:`.parameters`), and the registry (:mod:`.registry`), which finds every method,
in-tree or another package's, through the entry-point group ``workbench.methods``.

May import: measurement (:mod:`workbench.measure`), the task model and below. It never imports a
method package.
"""
