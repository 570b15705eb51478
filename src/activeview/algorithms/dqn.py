"""DQN and CQL-DQN: Q-learning of a Markov network on replayed transitions (Table I).

DQN (Mnih et al. 2013) learns online from scratch, exploring epsilon-greedily; CQL-DQN adds the
conservative regulariser CQL(H) (Kumar et al. 2020) with weight ``cql_alpha``, offline on the
Expert's buffer and, for CQL-DQN-Online, through the online fine-tuning stage too.
"""

from __future__ import annotations

from typing import Literal

import torch
from torch import Tensor

from activeview.algorithms.cql import cql_regularizer
from activeview.algorithms.functional import check_gamma, check_q, check_shape, td_loss
from activeview.algorithms.markov import (
    DEFAULT_NETWORK,
    MarkovModule,
    check_non_negative,
    check_positive,
    check_unit,
    split_transitions,
    target_network,
)
from activeview.models.encoders import ObservationConfig
from activeview.models.q_network import QNetworkConfig
from activeview.policies.markov import MarkovPolicy


class DQNModule(MarkovModule):
    """A Q-network trained by TD on transitions, with an optional CQL penalty.

    Args:
        network: the Q-network's sizes (its horizon is the episodes' T).
        observation: which encoders are on (the DT's config, so both see the same).
        learning_rate: Adam's learning rate.
        gamma: discount of the TD target.
        tau: Polyak weight of the target network's update (1 = a hard copy).
        target_update_every: gradient updates between target updates (1 with Polyak
            averaging; e.g. 500 with ``tau: 1`` for DQN's periodic copy).
        double_q: Double DQN's target (the online network picks the next action).
        loss: ``huber`` (DQN's error clipping) or ``mse``.
        cql_alpha: weight of the CQL(H) regulariser, 0 = plain DQN (CQL: 1).
        online_cql_alpha: its weight in the online stage; null = ``cql_alpha``.
        epsilon_start: exploration rate of the rollouts after epoch 0, decaying linearly...
        epsilon_end: ...to this one at epoch ``exploration_epochs`` and after.
        exploration_epochs: length of the decay in epochs (0 = ``epsilon_end`` throughout).
        method: the method's name in reports and run tags.
        seed: seeds validation and the per-epoch torch seed, so a resumed run is identical.
    """

    def __init__(
        self,
        network: QNetworkConfig = DEFAULT_NETWORK,
        observation: ObservationConfig = ObservationConfig(),
        learning_rate: float = 3e-4,
        gamma: float = 0.99,
        tau: float = 0.005,
        target_update_every: int = 1,
        double_q: bool = False,
        loss: Literal["huber", "mse"] = "huber",
        cql_alpha: float = 0.0,
        online_cql_alpha: float | None = None,
        epsilon_start: float = 1.0,
        epsilon_end: float = 0.05,
        exploration_epochs: int = 50,
        method: str = "dqn",
        seed: int = 0,
    ) -> None:
        super().__init__(network, observation)
        check_positive(learning_rate=learning_rate, target_update_every=target_update_every)
        check_unit(gamma=gamma, tau=tau, epsilon_start=epsilon_start, epsilon_end=epsilon_end)
        check_non_negative(
            cql_alpha=cql_alpha,
            online_cql_alpha=online_cql_alpha,
            exploration_epochs=exploration_epochs,
        )
        if loss not in ("huber", "mse"):
            raise ValueError(f"model.loss must be huber or mse, got {loss!r}")
        self.save_hyperparameters()
        self.model = self.make_network()
        self.target = target_network(self.model)

    @property
    def cql_weight(self) -> float:
        return self.stage_value(self.hparams.cql_alpha, self.hparams.online_cql_alpha)

    @property
    def epsilon(self) -> float:
        """The scheduled exploration rate at the current epoch."""
        hp = self.hparams
        if hp.exploration_epochs == 0:
            return hp.epsilon_end
        progress = min(1.0, self.current_epoch / hp.exploration_epochs)
        return hp.epsilon_start + progress * (hp.epsilon_end - hp.epsilon_start)

    def policy(self, temperature: float = 0.0) -> MarkovPolicy:
        """Greedy in Q at ``temperature`` 0; any positive one explores epsilon-greedily at
        the scheduled :attr:`epsilon` (Q-values are no logits to sample from)."""
        if temperature < 0:
            raise ValueError(f"temperature must be >= 0 (0 = greedy), got {temperature}")
        return MarkovPolicy(self.model, epsilon=self.epsilon if temperature > 0 else 0.0)

    def target_pairs(self):
        return [(self.target, self.model)]

    def training_step(self, batch: dict[str, torch.Tensor], batch_index: int) -> torch.Tensor:
        obs, next_obs = split_transitions(batch, self.model.keys)
        action = batch["action"]
        q = self.model(obs)
        with torch.no_grad():
            next_online = self.model(next_obs) if self.hparams.double_q else None
            target = dqn_targets(
                batch["reward"],
                batch["done"],
                self.target(next_obs),
                self.hparams.gamma,
                next_online,
            )
        td = td_loss(q, action, target, self.hparams.loss)
        weight = self.cql_weight
        conservative = cql_regularizer(q, action, weight) if weight > 0 else td.new_zeros(())
        loss = td + conservative
        self.check_finite(loss=loss)
        self.log_step_metrics(
            {
                "train/loss": loss,
                "train/td_loss": td,
                "train/cql": conservative,
                "train/q_taken": q.gather(1, action[:, None]).mean(),
            },
            batch_size=int(action.shape[0]),
        )
        return loss

    def configure_optimizers(self) -> torch.optim.Optimizer:
        return torch.optim.Adam(self.model.parameters(), lr=self.hparams.learning_rate, fused=True)


def dqn_targets(
    reward: Tensor,
    done: Tensor,
    next_q_target: Tensor,
    gamma: float,
    next_q_online: Tensor | None = None,
) -> Tensor:
    """TD targets y = r + gamma (1 - done) Q_target(s', a*) (B,).

    DQN (Mnih et al. 2013): a* = argmax_a Q_target(s', a). Double DQN (van Hasselt et al.
    2016, Sec. "Double DQN") when ``next_q_online`` is given: a* = argmax_a Q_online(s', a),
    which decouples action selection from evaluation to reduce the max's overestimation.
    """
    check_gamma(gamma)
    check_q("next_q_target", next_q_target)
    batch = next_q_target.shape[:1]
    check_shape("reward", reward, batch)
    check_shape("done", done, batch)
    if next_q_online is None:
        next_value = next_q_target.max(dim=1).values  # (B,)
    else:
        check_shape("next_q_online", next_q_online, tuple(next_q_target.shape))
        best = next_q_online.argmax(dim=1, keepdim=True)  # (B, 1)
        next_value = next_q_target.gather(1, best).squeeze(1)  # (B,)
    not_done = 1.0 - done.to(next_value.dtype)
    return (reward + gamma * not_done * next_value).detach()
