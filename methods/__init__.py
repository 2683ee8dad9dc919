"""The in-tree methods; importing this package registers each of them.

Every module here keeps its heavy imports (torch, casadi) inside the code that needs them, so
that listing methods stays fast. The peers (:mod:`methods.peers`) are registered only where the
optional extra ``peers`` is installed.
"""

from methods import (
    direct_inverse,  # noqa: F401
    jacobian_transpose,  # noqa: F401
    peers,
    pseudoinverse,  # noqa: F401
    sequential_network,  # noqa: F401
    trajopt,  # noqa: F401
)

if peers.registered("pink"):
    from methods.peers import pink_ik  # noqa: F401
if peers.registered("rtb-lm"):
    from methods.peers import rtb_ik  # noqa: F401
