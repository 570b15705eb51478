"""The learning methods of Table I, one module each, with its losses beside it.

``dt`` is the Decision Transformer (the paper's method); ``dqn``, ``sac`` and ``reinforce`` are
the Markov baselines, built on ``markov``'s shared module base, with ``cql`` the conservative
regulariser of their offline variants and ``functional`` the tensor maths they share. Networks
live in :mod:`activeview.models`; the data, the online stage and checkpoints in
:mod:`activeview.training`.
"""

from activeview.algorithms.dqn import DQNModule
from activeview.algorithms.dt import DecisionTransformerModule
from activeview.algorithms.markov import MarkovModule
from activeview.algorithms.reinforce import ReinforceModule
from activeview.algorithms.sac import SACModule

__all__ = [
    "DQNModule",
    "DecisionTransformerModule",
    "MarkovModule",
    "ReinforceModule",
    "SACModule",
]
