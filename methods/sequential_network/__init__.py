"""The sequential-network learner of Jordan (1988), registered as ``sequential-network``.

Modules: :mod:`.params` (the parameters), :mod:`.forward_model` (system identification, eq. 9),
:mod:`.network` (plan, state, hidden and articulatory units), :mod:`.functional` (a logistic
layer exact under batching), :mod:`.trial` (a learning trial, eq. 13, and recall),
:mod:`.optim` (momentum, Adam), :mod:`.learner` (the batched training loop and its phases) and
:mod:`.method` (the workbench method). Only :mod:`.params` and :mod:`.method` are imported
here; they do not import Torch.
"""

from methods.sequential_network.method import SequentialNetwork
from methods.sequential_network.params import SequentialNetworkParams

__all__ = ["SequentialNetwork", "SequentialNetworkParams"]
