"""A Markov network (Q-values or actor logits) as a batched motion policy.

The policy sees the current observation and step only: the Markov baselines of the paper. The
target's class is read from the bank at reset, as the Decision Transformer's policy does (it is
the task the robot is given, not privileged state).
"""

from __future__ import annotations

import numpy as np
import torch

from activeview.data.bank import SceneBank
from activeview.envs.batched import Info, Observation
from activeview.models.q_network import TIMESTEP, QNetwork
from activeview.policies.base import Seed
from activeview.policies.decision_transformer import FeatureLookup, observation_tensors
from activeview.utils.errors import ConfigError


class MarkovPolicy:
    """Actions from the outputs of a :class:`QNetwork` at the current observation.

    ``temperature=0`` takes the argmax (greedy in Q, or the actor's mode); a positive one
    samples from ``softmax(outputs / temperature)`` (the SAC and REINFORCE actors at 1).
    ``epsilon`` then replaces each action by a uniform one with that probability (DQN's
    exploration). The caller puts the network in eval mode; it runs on its own device.
    """

    def __init__(self, network: QNetwork, temperature: float = 0.0, epsilon: float = 0.0) -> None:
        if temperature < 0:
            raise ValueError(f"temperature must be >= 0 (0 = greedy), got {temperature}")
        if not 0.0 <= epsilon <= 1.0:
            raise ValueError(f"epsilon must be in [0, 1], got {epsilon}")
        self.network = network
        self.keys = network.observation.keys
        self.temperature = temperature
        self.epsilon = epsilon
        self._target_class: torch.Tensor | None = None
        self._features = FeatureLookup(self.keys)
        self._generator = torch.Generator()

    def reset(
        self, bank: SceneBank, pose: np.ndarray, slot: np.ndarray, horizon: int, seed: Seed
    ) -> None:
        trained = self.network.config.horizon
        if self.network.config.timestep and horizon > trained:
            raise ConfigError(
                f"the network was trained for horizon T={trained}, cannot run episodes of "
                f"{horizon} steps: evaluate with --horizon <= {trained}"
            )
        self._target_class = torch.from_numpy(bank.target_class(pose, slot).astype(np.int64))
        self._features.reset(bank)
        sequence = np.random.SeedSequence(seed) if isinstance(seed, int) else seed
        self._generator = torch.Generator().manual_seed(int(sequence.generate_state(1)[0]))

    @torch.no_grad()
    def act(self, obs: Observation, info: Info, t: int) -> np.ndarray:
        if self._target_class is None:
            raise RuntimeError("call reset() before act()")
        step = observation_tensors(obs, self._target_class, self.keys)
        step |= self._features(info["pose"])
        step[TIMESTEP] = torch.full_like(self._target_class, t)
        device = next(self.network.parameters()).device
        outputs = self.network({key: value.to(device) for key, value in step.items()})
        return self.choose(outputs.float().cpu()).numpy()

    def choose(self, outputs: torch.Tensor) -> torch.Tensor:
        """(B,) actions for (B, A) network outputs, drawn from this policy's generator."""
        if self.temperature == 0:
            action = outputs.argmax(dim=-1)
        else:
            probabilities = torch.softmax(outputs / self.temperature, dim=-1)
            action = torch.multinomial(probabilities, 1, generator=self._generator).squeeze(1)
        if self.epsilon > 0:
            explore = torch.rand(action.shape, generator=self._generator) < self.epsilon
            uniform = torch.randint(0, outputs.shape[-1], action.shape, generator=self._generator)
            action = torch.where(explore, uniform, action)
        return action
