"""REINFORCE: Monte Carlo policy gradient of a Markov actor (Table I; Ammirato et al. 2017).

On-policy: the experiment's buffer holds exactly one rollout (``data.buffer_size`` equal to
``online.episodes_per_rollout``), so every epoch trains on the episodes the current policy has
just played and the next rollout replaces them. Batches are whole episodes with their rewards.
"""

from __future__ import annotations

from typing import Literal

import torch
import torch.nn.functional as F
from torch import Tensor

from activeview.algorithms.functional import check_gamma, check_shape, entropy
from activeview.algorithms.markov import (
    DEFAULT_NETWORK,
    MarkovModule,
    check_non_negative,
    check_positive,
    check_unit,
)
from activeview.models.encoders import ObservationConfig
from activeview.models.q_network import QNetworkConfig

Baseline = Literal["none", "mean", "per_step_mean"]
_EPS = 1e-8


class ReinforceModule(MarkovModule):
    """A categorical actor trained by ``-log pi(a_t|o_t) (G_t - b) - w * entropy``.

    Args:
        network: the actor's sizes (its horizon is the episodes' T).
        observation: which encoders are on (the DT's config, so both see the same).
        learning_rate: Adam's learning rate.
        gamma: discount of the returns-to-go G_t.
        baseline: b = ``none``, the batch ``mean`` of G or its ``per_step_mean`` (default:
            the mean return-to-go of the batch's episodes at the same step).
        normalize: divide the advantages by their standard deviation.
        entropy_weight: w of the entropy bonus, against an early collapse to one action.
        method: the method's name in reports and run tags.
        seed: seeds validation and the per-epoch torch seed, so a resumed run is identical.
    """

    batch_kind = "episodes"

    def __init__(
        self,
        network: QNetworkConfig = DEFAULT_NETWORK,
        observation: ObservationConfig = ObservationConfig(),
        learning_rate: float = 1e-3,
        gamma: float = 0.99,
        baseline: Baseline = "per_step_mean",
        normalize: bool = True,
        entropy_weight: float = 0.01,
        method: str = "reinforce",
        seed: int = 0,
    ) -> None:
        super().__init__(network, observation)
        check_positive(learning_rate=learning_rate)
        check_unit(gamma=gamma)
        check_non_negative(entropy_weight=entropy_weight)
        if baseline not in ("none", "mean", "per_step_mean"):
            raise ValueError(
                f"model.baseline must be none, mean or per_step_mean, got {baseline!r}"
            )
        self.save_hyperparameters()
        self.model = self.make_network()  # the actor: its outputs are logits

    def training_step(self, batch: dict[str, torch.Tensor], batch_index: int) -> torch.Tensor:
        action, reward = batch["action"], batch["reward"]  # (B, T)
        flat = {key: batch[key].flatten(0, 1) for key in self.model.keys}
        logits = self.model(flat)  # (B*T, A)
        log_prob = F.log_softmax(logits, dim=-1).gather(1, action.reshape(-1, 1))
        hp = self.hparams
        policy_loss = reinforce_loss(
            log_prob.view(action.shape), reward, hp.gamma, hp.baseline, hp.normalize
        )
        bonus = entropy(logits).mean()
        loss = policy_loss - hp.entropy_weight * bonus
        self.check_finite(loss=loss)
        self.log_step_metrics(
            {
                "train/loss": loss,
                "train/policy_loss": policy_loss,
                "train/entropy": bonus,
                "train/return": reward.sum(dim=1).mean(),
            },
            batch_size=int(action.shape[0]),
        )
        return loss

    def configure_optimizers(self) -> torch.optim.Optimizer:
        return torch.optim.Adam(self.model.parameters(), lr=self.hparams.learning_rate, fused=True)


def discounted_returns_to_go(reward: Tensor, gamma: float) -> Tensor:
    """Discounted returns-to-go G_t = sum_{t' >= t} gamma^(t' - t) r_t' (B, T)."""
    check_gamma(gamma)
    if reward.dim() != 2:
        raise ValueError(f"reward must have shape (B, T), got {tuple(reward.shape)}")
    steps = torch.arange(reward.shape[1], device=reward.device)
    lag = steps[None, :] - steps[:, None]  # (T, T): t' - t
    # an upper-triangular discount matrix: T is small and this avoids dividing by gamma^t
    discount = torch.where(lag >= 0, gamma ** lag.clamp(min=0).to(reward.dtype), 0.0)
    return reward @ discount.T


def reinforce_loss(
    log_prob: Tensor,
    reward: Tensor,
    gamma: float,
    baseline: Baseline = "none",
    normalize: bool = False,
) -> Tensor:
    """REINFORCE loss -mean(log pi(a_t|s_t) * (G_t - b)) over the B x T taken actions (scalar).

    Williams 1992 with returns-to-go G_t (causality); Ammirato et al. 2017 train their active
    vision policy this way. ``baseline``: b = 0 (``none``), the batch mean of G (``mean``) or
    its batch mean per time step (``per_step_mean``). ``normalize`` divides the advantages by
    their standard deviation. Advantages are detached.
    """
    check_shape("log_prob", log_prob, tuple(reward.shape))
    g = discounted_returns_to_go(reward, gamma)  # (B, T)
    if baseline == "none":
        advantage = g
    elif baseline == "mean":
        advantage = g - g.mean()
    elif baseline == "per_step_mean":
        advantage = g - g.mean(dim=0, keepdim=True)
    else:
        raise ValueError(f"baseline must be 'none', 'mean' or 'per_step_mean', got {baseline!r}")
    if normalize:
        advantage = advantage / (advantage.std(correction=0) + _EPS)
    return -(log_prob * advantage.detach()).mean()
