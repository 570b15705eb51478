"""What the Markov baselines (REINFORCE, DQN, SAC and their CQL variants) share.

A Markov policy decides from the current observation and step only (context K = 1), with a
:class:`QNetwork` over the same :class:`ObservationEncoder` as the Decision Transformer's. The
modules differ in their batches (transitions or whole episodes) and losses; the interface to
``activeview fit``, validation and checkpoints is :class:`PolicyModule`'s.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping

import torch
from torch import Tensor, nn

from activeview.algorithms.functional import soft_update
from activeview.models.encoders import ObservationConfig
from activeview.models.q_network import QNetwork, QNetworkConfig
from activeview.policies.markov import MarkovPolicy
from activeview.training.policy_module import PolicyModule, TrainingDivergedError
from activeview.training.windows import NEXT

DEFAULT_NETWORK = QNetworkConfig()  # frozen: safe to share as a default argument


class MarkovModule(PolicyModule):
    """Base of the Markov baselines' modules; ``model`` is the network that acts.

    Subclasses with target networks return (target, online) pairs from :meth:`target_pairs`
    and set the hparams ``tau`` and ``target_update_every``: after every ``target_update_every``
    gradient updates each target moves by Polyak averaging with ``tau`` (1 = a hard copy).
    """

    batch_kind = "transitions"
    model: QNetwork

    def __init__(self, network: QNetworkConfig, observation: ObservationConfig) -> None:
        super().__init__()
        self.network_config = network
        self.observation_config = observation
        # Counted here rather than by global_step, which counts every optimiser's steps.
        self.register_buffer("updates", torch.zeros((), dtype=torch.int64))

    @property
    def horizon(self) -> int:
        return self.network_config.horizon

    @property
    def context(self) -> int:
        return 1

    def make_network(self) -> QNetwork:
        return QNetwork(self.network_config, self.observation_config)

    def policy(self, temperature: float = 0.0) -> MarkovPolicy:
        """Greedy at 0, else samples ``softmax(model outputs / temperature)``."""
        return MarkovPolicy(self.model, temperature=temperature)

    def target_pairs(self) -> list[tuple[nn.Module, nn.Module]]:
        return []

    def on_train_batch_end(self, outputs, batch, batch_index: int) -> None:
        self.updates += 1
        pairs = self.target_pairs()
        if pairs and int(self.updates) % self.hparams.target_update_every == 0:
            for target, online in pairs:
                soft_update(target, online, self.hparams.tau)

    def check_finite(self, **losses: Tensor) -> None:
        for name, loss in losses.items():
            if not torch.isfinite(loss):
                raise TrainingDivergedError(
                    f"the {name} is {loss.item()} at update {int(self.updates)} (epoch "
                    f"{self.current_epoch}): lower the model's learning rates, then resume "
                    "from the last checkpoint"
                )


def target_network(network: QNetwork) -> QNetwork:
    """A frozen copy of ``network``, moved towards it by :func:`soft_update` only."""
    target = copy.deepcopy(network)
    target.requires_grad_(False)
    return target


def split_transitions(
    batch: Mapping[str, Tensor], keys: tuple[str, ...]
) -> tuple[dict[str, Tensor], dict[str, Tensor]]:
    """The observations ``o_t`` and ``o_{t+1}`` of a transition batch, under the same keys."""
    return {key: batch[key] for key in keys}, {key: batch[NEXT + key] for key in keys}


def check_unit(**values: float) -> None:
    for name, value in values.items():
        if not 0.0 <= value <= 1.0:
            raise ValueError(f"model.{name} must be in [0, 1], got {value}")


def check_positive(**values: float) -> None:
    for name, value in values.items():
        if not value > 0:
            raise ValueError(f"model.{name} must be positive, got {value}")


def check_non_negative(**values: float | None) -> None:
    for name, value in values.items():
        if value is not None and not value >= 0:
            raise ValueError(f"model.{name} must be >= 0, got {value}")
