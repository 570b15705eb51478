"""CQL(H), the conservative regulariser of CQL-DQN and CQL-SAC (Kumar et al. 2020)."""

from __future__ import annotations

import torch
from torch import Tensor

from activeview.algorithms.functional import taken_q


def cql_regularizer(q: Tensor, action: Tensor, alpha: float = 1.0) -> Tensor:
    """CQL(H) conservative penalty alpha * E_s[logsumexp_a Q(s, a) - Q(s, a_data)] (scalar).

    Kumar et al. 2020, Eq. 4, for discrete actions (the logsumexp is exact). Added to the TD
    loss, it pushes Q down on all actions and up on the dataset's. It is >= 0, with log A
    for a state whose Q-values are all equal.
    """
    q_taken = taken_q(q, action)  # (B,)
    return alpha * (torch.logsumexp(q, dim=1) - q_taken).mean()
