"""The sequential-network learner of Jordan (1988), registered as ``sequential-network``.

Modules: :mod:`.params` (the parameters), :mod:`.forward_model` (system identification, eq. 9),
:mod:`.model_check` (the model measured against the plant, re-identification), :mod:`.online`
(the model learned on the learner's own experience, beyond the paper), :mod:`.network` (plan,
state, hidden and articulatory units), :mod:`.functional` (a logistic layer exact under
batching), :mod:`.trial` (the passes of a learning trial and of a recall), :mod:`.eq13` (the
learning signal), :mod:`.training` (the per-network phases), :mod:`.optim` (momentum, Adam),
:mod:`.learner` (the batched training loop) and :mod:`.method` (the workbench method).
Only :mod:`.params` and :mod:`.method` are imported
here; they do not import Torch.
"""

from methods.sequential_network.method import SequentialNetwork
from methods.sequential_network.params import SequentialNetworkParams

__all__ = ["SequentialNetwork", "SequentialNetworkParams"]
