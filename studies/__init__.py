"""Studies: declarative grids of tasks x methods x seeds, one module each.

The study runner and the first studies (``compare``, the paper's simulations) come with the
comparison-study work; until then this package holds none and ``workbench list`` says so.
"""

from __future__ import annotations


def available() -> list[str]:
    """Names of the registered studies."""
    return []
