"""The networks of the learned policies: observation encoders, the Decision Transformer and the
Markov baselines' Q-network. Losses and training live in :mod:`activeview.algorithms`."""

from activeview.models.decision_transformer import DecisionTransformer, DTConfig
from activeview.models.encoders import (
    ImageEncoderConfig,
    ObservationConfig,
    ObservationEncoder,
    TargetEncoderConfig,
)
from activeview.models.q_network import QNetwork, QNetworkConfig

__all__ = [
    "DTConfig",
    "DecisionTransformer",
    "ImageEncoderConfig",
    "ObservationConfig",
    "ObservationEncoder",
    "QNetwork",
    "QNetworkConfig",
    "TargetEncoderConfig",
]
