"""The paper's reproduction: its simulations as studies, each claim beside our measurement.

Holds :mod:`.reproduction`: :class:`~.reproduction.PaperStudy` (a simulation, its claim, its
measures and the rule that judges them), the suite of them, the learned-first verdicts under the
protocol, each study's ``finding.json`` and ``summary.md``, and running a suite in worker
processes. The studies themselves are ``studies/paper_*.py``.

May import: running, the store and everything below (it stands on the reports' floor, beside
:mod:`workbench.reports`, and imports nothing of it).
"""
