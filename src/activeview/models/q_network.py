"""The Markov baselines' network: one observation -> one value (or logit) per action.

The same :class:`ObservationEncoder` as the Decision Transformer's turns the current observation
into a token, a learned timestep embedding is added (the DT adds one to its tokens too), and an
MLP maps it to A outputs. DQN and the SAC critics read them as Q-values; the SAC and REINFORCE
actors as the logits of a categorical policy. No history: that is the DT's advantage on test.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import torch
from torch import Tensor, nn

from activeview.models.encoders import ObservationConfig, ObservationEncoder, require_keys
from activeview.world.catalog import N_ACTIONS

TIMESTEP = "timestep"


@dataclass(frozen=True)
class QNetworkConfig:
    """Sizes of a Markov network (the ``model.network`` block).

    Args:
        embed_dim: width of the observation token (default 128, the DT's n_embd).
        hidden: widths of the MLP's hidden layers (default two of 256).
        horizon: steps per episode T, the size of the timestep embedding (default 10).
        timestep: add the embedding of the step t to the token (default on). Episodes end by
            time, so the value of an observation depends on the steps left; without t the
            Bellman targets of the same view at t = 0 and t = T - 1 contradict each other.
    """

    embed_dim: int = 128
    hidden: tuple[int, ...] = (256, 256)
    horizon: int = 10
    timestep: bool = True

    def __post_init__(self) -> None:
        object.__setattr__(self, "hidden", tuple(self.hidden))
        if self.embed_dim < 1 or self.horizon < 1:
            raise ValueError(
                f"model.network.embed_dim={self.embed_dim} and horizon={self.horizon} must be >= 1"
            )
        if not self.hidden or min(self.hidden) < 1:
            raise ValueError(
                f"model.network.hidden={self.hidden} must be a non-empty list of positive widths"
            )


class QNetwork(nn.Module):
    """Observations flattened over the batch -> (N, n_actions) action values or logits.

    Reads the keys of ``observation.keys`` in the :class:`ObservationEncoder` layout and, with
    ``config.timestep``, ``timestep`` (N,) int64 in [0, T).
    """

    def __init__(
        self, config: QNetworkConfig, observation: ObservationConfig, n_actions: int = N_ACTIONS
    ) -> None:
        super().__init__()
        self.config = config
        self.n_actions = n_actions
        self.observation = ObservationEncoder(observation, config.embed_dim)
        self.embed_timestep = None
        if config.timestep:
            self.embed_timestep = nn.Embedding(config.horizon, config.embed_dim)
            nn.init.normal_(self.embed_timestep.weight, std=0.02)
        layers: list[nn.Module] = []
        width = config.embed_dim
        for hidden in config.hidden:
            layers += [nn.Linear(width, hidden), nn.GELU()]
            width = hidden
        layers.append(nn.Linear(width, n_actions))
        self.head = nn.Sequential(*layers)

    @property
    def keys(self) -> tuple[str, ...]:
        """The batch keys the network reads."""
        return self.observation.keys + ((TIMESTEP,) if self.config.timestep else ())

    def forward(self, obs: Mapping[str, Tensor]) -> Tensor:
        return self.decide(self.encode(obs), obs)

    def encode(self, obs: Mapping[str, Tensor]) -> Tensor:
        """The observation encoder's tokens (N, embed_dim): what networks can share."""
        require_keys(obs, self.keys)
        return self.observation(obs)

    def decide(self, token: Tensor, obs: Mapping[str, Tensor]) -> Tensor:
        """Tokens of :meth:`encode` (and ``obs``'s timestep) -> (N, n_actions) outputs."""
        if self.embed_timestep is not None:
            timestep = obs[TIMESTEP]
            if timestep.shape != token.shape[:1] or timestep.dtype != torch.int64:
                raise ValueError(
                    f"observation 'timestep' must be (N,)=({token.shape[0]},) int64, got "
                    f"{tuple(timestep.shape)} {timestep.dtype}"
                )
            token = token + self.embed_timestep(timestep)
        return self.head(token)
