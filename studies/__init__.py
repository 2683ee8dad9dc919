"""The in-tree studies, one module each: ``workbench run NAME`` runs the module's ``STUDY``.

A ``STUDY`` is a :class:`workbench.running.study.Study` (a grid of tasks x methods x seeds), a
:class:`workbench.paper.reproduction.PaperStudy` (one of the paper's simulations,
``paper_*.py``) or a :class:`workbench.paper.reproduction.PaperSuite` (``paper``: all of them).
The study catalogue (:mod:`workbench.running.catalogue`) finds them through this project's entry
points (``pyproject.toml``, group ``workbench.studies``), as it finds another package's. Modules
whose names start with ``_`` hold shared code.
"""
