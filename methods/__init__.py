"""The in-tree methods, one module (or subpackage) each.

The registry finds them through this project's entry points (``pyproject.toml``, group
``workbench.methods``), as it finds any other package's; nothing imports this package by name.
Every module here keeps its heavy imports (torch, casadi) inside the code that needs them, so
that listing methods stays fast. The peers (:mod:`methods.peers`) are available only where the
optional extra ``peers`` is installed.
"""
