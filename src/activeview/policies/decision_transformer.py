"""A trained Decision Transformer as a batched motion policy (the paper's inference procedure).

The policy keeps the last K steps of every episode's history. The first return-to-go is the
target return (the paper uses the horizon T, the most reward an episode can collect) and each
received reward is subtracted from it: R_{t+1} = R_t - r_t.
"""

from __future__ import annotations

import numpy as np
import torch

from activeview.data.bank import SceneBank
from activeview.data.features import bank_features, cached_name
from activeview.envs.batched import Info, Observation
from activeview.models.decision_transformer import DecisionTransformer, LayerCache
from activeview.policies.base import Seed
from activeview.utils.errors import ConfigError


class FeatureLookup:
    """A view's cached features by pose index, for the ``cached:<encoder>`` keys of a model.

    The env's observations hold pixels; a policy whose model reads cached features looks them
    up at ``info["pose"]``, loaded once per scene bank (attached, or read from its dataset).
    """

    def __init__(self, keys: tuple[str, ...]) -> None:
        self.names = {key: name for key in keys if (name := cached_name(key)) is not None}
        self._bank: SceneBank | None = None
        self._features: dict[str, np.ndarray] = {}

    def reset(self, bank: SceneBank) -> None:
        if self.names and bank is not self._bank:
            self._features = {key: bank_features(bank, name) for key, name in self.names.items()}
            self._bank = bank

    def __call__(self, pose: np.ndarray) -> dict[str, torch.Tensor]:
        return {key: torch.from_numpy(value[pose]) for key, value in self._features.items()}


def observation_tensors(
    obs: Observation, target_class: torch.Tensor, keys: tuple[str, ...]
) -> dict[str, torch.Tensor]:
    """The env's batched observation in the model's per-step layout (channels first), without
    the ``cached:`` keys (see :class:`FeatureLookup`)."""
    step: dict[str, torch.Tensor] = {}
    if "rgb" in keys:
        step["rgb"] = torch.from_numpy(obs["rgb"]).permute(0, 3, 1, 2)
    if "depth" in keys:
        step["depth"] = torch.from_numpy(obs["depth"]).permute(0, 3, 1, 2)
    if "target" in keys:
        step["target"] = torch.from_numpy(obs["target"]).float()
    if "target_class" in keys:
        step["target_class"] = target_class
    return step


class DecisionTransformerPolicy:
    """Greedy (``temperature=0``) or sampled actions of a :class:`DecisionTransformer`.

    ``target_return=None`` uses the horizon T. The caller puts the model in eval mode (dropout
    off); the policy runs it on whatever device it lives on.
    """

    def __init__(
        self,
        model: DecisionTransformer,
        target_return: float | None = None,
        temperature: float = 0.0,
    ) -> None:
        if temperature < 0:
            raise ValueError(f"temperature must be >= 0 (0 = greedy), got {temperature}")
        self.model = model
        self.keys = model.observation.keys
        self.context = model.config.context
        self.target_return = target_return
        self.temperature = temperature
        self._history: dict[str, list[torch.Tensor]] = {}
        self._cache: list[LayerCache] | None = None
        self._features = FeatureLookup(self.keys)
        self._target_class = torch.zeros(0, dtype=torch.int64)
        self._generator = torch.Generator()

    def reset(
        self, bank: SceneBank, pose: np.ndarray, slot: np.ndarray, horizon: int, seed: Seed
    ) -> None:
        if horizon > self.model.config.horizon:
            raise ConfigError(
                f"the model was trained for horizon T={self.model.config.horizon}, "
                f"cannot run episodes of {horizon} steps: evaluate with --horizon <= "
                f"{self.model.config.horizon}"
            )
        # The target's class is the task the robot is given, not privileged state.
        self._target_class = torch.from_numpy(bank.target_class(pose, slot).astype(np.int64))
        self._features.reset(bank)
        self._history = {key: [] for key in ("observation", "rtg", "action")}
        # Decoded step by step where the episode fits in the context (no window slides).
        fits = horizon <= self.context and self.model.config.kv_cache
        self._cache = self.model.new_cache() if fits else None
        start = float(horizon if self.target_return is None else self.target_return)
        self._rtg = torch.full((len(pose),), start)
        sequence = np.random.SeedSequence(seed) if isinstance(seed, int) else seed
        self._generator = torch.Generator().manual_seed(int(sequence.generate_state(1)[0]))

    @torch.no_grad()
    def act(self, obs: Observation, info: Info, t: int) -> np.ndarray:
        if not self._history:
            raise RuntimeError("call reset() before act()")
        if t > 0:
            # The reward of the last step is the score at the pose it reached.
            self._rtg = self._rtg - torch.from_numpy(info["score"]).float()
        device = next(self.model.parameters()).device
        observation = observation_tensors(obs, self._target_class, self.keys)
        observation |= self._features(info["pose"])
        step = {
            # Each view is encoded once and its token reused while it stays in the context.
            "observation": self.model.encode({k: v.to(device) for k, v in observation.items()}),
            "rtg": self._rtg.to(device),
            "action": torch.zeros_like(self._target_class, device=device),  # a_t follows o_t
        }
        for key, value in step.items():
            self._history[key] = [*self._history[key][-(self.context - 1) :], value]
        if self._cache is not None:
            previous = self._history["action"][-2] if t > 0 else None
            logits = self.model.decode(dict(step, action=previous), t, self._cache)
        else:
            length = len(self._history["rtg"])
            batch = {key: torch.stack(values, dim=1) for key, values in self._history.items()}
            batch["timestep"] = torch.arange(t - length + 1, t + 1, device=device).expand(
                len(self._rtg), length
            )
            logits = self.model(batch, last_only=True)[:, -1]
        action = self._choose(logits.float().cpu())
        self._history["action"][-1] = action.to(device)
        return action.numpy()

    def _choose(self, logits: torch.Tensor) -> torch.Tensor:
        if self.temperature == 0:
            return logits.argmax(dim=-1)
        probabilities = torch.softmax(logits / self.temperature, dim=-1)
        return torch.multinomial(probabilities, 1, generator=self._generator).squeeze(1)
