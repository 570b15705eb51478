"""Discrete SAC and CQL-SAC: an actor and twin critics on replayed transitions (Table I).

SAC for discrete actions (Christodoulou 2019) with its automatic temperature learns online from
scratch; CQL-SAC adds CQL(H) (Kumar et al. 2020) to both critics, offline on the Expert's buffer
and, for CQL-SAC-Online, through the online fine-tuning stage too. Actor, critics and
temperature have their own optimisers (Lightning's manual optimisation), as in CleanRL.
"""

from __future__ import annotations

import math

import torch
from torch import Tensor, nn

from activeview.algorithms.cql import cql_regularizer
from activeview.algorithms.functional import (
    check_gamma,
    check_shape,
    detached,
    entropy,
    policy_probs,
    td_loss,
)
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


class SACModule(MarkovModule):
    """A categorical actor (``model``) and two critics with Polyak-averaged targets.

    Args:
        network: sizes shared by the actor and the critics (its horizon is the episodes' T).
        observation: which encoders are on (the DT's config); each network has its own.
        actor_learning_rate, critic_learning_rate, alpha_learning_rate: Adam's learning rates.
        gamma: discount of the soft TD target.
        tau: Polyak weight of the target critics' update (1 = a hard copy).
        target_update_every: gradient updates between target updates.
        initial_alpha: the entropy temperature before tuning (CleanRL: 1).
        target_entropy_scale: the temperature is tuned towards an entropy of this fraction of
            the uniform policy's, ``scale * log(7)``. 0.89 (CleanRL's discrete SAC), not
            Christodoulou's 0.98: at 0.98 the target is almost uniform, so alpha keeps rising
            and the policy stays close to random with only seven actions.
        cql_alpha: weight of the CQL(H) regulariser on each critic, 0 = plain SAC (CQL: 1).
        online_cql_alpha: its weight in the online stage; null = ``cql_alpha``.
        shared_encoder: one observation encoder for the actor and both critics, trained by the
            critics' loss only (the actor's gradient stops at its token), and one target
            encoder for both target critics, as in SAC-AE (Yarats et al. 2021) and DrQ. Beyond
            the paper, which states no SAC architecture: an update runs three encoder passes
            instead of six. Default false: a network each.
        method: the method's name in reports and run tags.
        seed: seeds validation and the per-epoch torch seed, so a resumed run is identical.
    """

    def __init__(
        self,
        network: QNetworkConfig = DEFAULT_NETWORK,
        observation: ObservationConfig = ObservationConfig(),
        actor_learning_rate: float = 3e-4,
        critic_learning_rate: float = 3e-4,
        alpha_learning_rate: float = 3e-4,
        gamma: float = 0.99,
        tau: float = 0.005,
        target_update_every: int = 1,
        initial_alpha: float = 1.0,
        target_entropy_scale: float = 0.89,
        cql_alpha: float = 0.0,
        online_cql_alpha: float | None = None,
        shared_encoder: bool = False,
        method: str = "sac",
        seed: int = 0,
    ) -> None:
        super().__init__(network, observation)
        check_positive(
            actor_learning_rate=actor_learning_rate,
            critic_learning_rate=critic_learning_rate,
            alpha_learning_rate=alpha_learning_rate,
            target_update_every=target_update_every,
            initial_alpha=initial_alpha,
        )
        check_unit(gamma=gamma, tau=tau, target_entropy_scale=target_entropy_scale)
        check_non_negative(cql_alpha=cql_alpha, online_cql_alpha=online_cql_alpha)
        self.save_hyperparameters()
        self.automatic_optimization = False
        self.model = self.make_network()  # the actor: its outputs are logits
        self.q1, self.q2 = self.make_network(), self.make_network()
        if shared_encoder:
            self.q2.observation = self.model.observation = self.q1.observation
        self.q1_target, self.q2_target = target_network(self.q1), target_network(self.q2)
        if shared_encoder:
            self.q2_target.observation = self.q1_target.observation
        self.log_alpha = nn.Parameter(torch.tensor(math.log(initial_alpha)))
        self.target_entropy = default_target_entropy(self.model.n_actions, target_entropy_scale)

    @property
    def cql_weight(self) -> float:
        return self.stage_value(self.hparams.cql_alpha, self.hparams.online_cql_alpha)

    def target_pairs(self) -> list[tuple[nn.Module, nn.Module]]:
        # One pair of both critics: a shared encoder's parameters appear (and move) once.
        targets, critics = (self.q1_target, self.q2_target), (self.q1, self.q2)
        return [(nn.ModuleList(targets), nn.ModuleList(critics))]

    def critic_tokens(self, obs: dict[str, Tensor], target: bool = False) -> tuple[Tensor, Tensor]:
        """Both critics' (or target critics') tokens of ``obs``; one pass if they share it."""
        first, second = (self.q1_target, self.q2_target) if target else (self.q1, self.q2)
        token = first.encode(obs)
        return token, token if self.hparams.shared_encoder else second.encode(obs)

    def training_step(self, batch: dict[str, torch.Tensor], batch_index: int) -> None:
        actor_optimizer, critic_optimizer, alpha_optimizer = self.optimizers()
        obs, next_obs = split_transitions(batch, self.model.keys)
        action = batch["action"]
        alpha = self.log_alpha.exp().detach()
        with torch.no_grad():
            next_token1, next_token2 = self.critic_tokens(next_obs, target=True)
            target = discrete_sac_critic_target(
                batch["reward"],
                batch["done"],
                self.model(next_obs),
                self.q1_target.decide(next_token1, next_obs),
                self.q2_target.decide(next_token2, next_obs),
                alpha,
                self.hparams.gamma,
            )
        token1, token2 = self.critic_tokens(obs)
        q1, q2 = self.q1.decide(token1, obs), self.q2.decide(token2, obs)
        td = td_loss(q1, action, target, "mse") + td_loss(q2, action, target, "mse")
        weight = self.cql_weight
        conservative = td.new_zeros(())
        if weight > 0:
            conservative = cql_regularizer(q1, action, weight) + cql_regularizer(q2, action, weight)
        critic_loss = td + conservative
        self.check_finite(critic_loss=critic_loss)
        critic_optimizer.zero_grad()
        self.manual_backward(critic_loss)
        critic_optimizer.step()

        # The critics' values before their update weigh the actor: one step of lag, two
        # forward passes fewer. A shared encoder's tokens are the critics', before the update.
        if self.hparams.shared_encoder:
            logits = self.model.decide(token1.detach(), obs)
        else:
            logits = self.model(obs)
        actor_loss = discrete_sac_actor_loss(logits, q1.detach(), q2.detach(), alpha)
        self.check_finite(actor_loss=actor_loss)
        actor_optimizer.zero_grad()
        self.manual_backward(actor_loss)
        actor_optimizer.step()

        alpha_loss = discrete_sac_alpha_loss(logits.detach(), self.log_alpha, self.target_entropy)
        alpha_optimizer.zero_grad()
        self.manual_backward(alpha_loss)
        alpha_optimizer.step()
        self.log_step_metrics(
            {
                "train/critic_loss": critic_loss,
                "train/td_loss": td,
                "train/cql": conservative,
                "train/actor_loss": actor_loss,
                "train/alpha": alpha,
                "train/entropy": entropy(logits.detach()).mean(),
            },
            batch_size=int(action.shape[0]),
        )

    def configure_optimizers(self) -> list[torch.optim.Optimizer]:
        hp = self.hparams
        critics = nn.ModuleList([self.q1, self.q2]).parameters()  # a shared encoder once
        encoder = {id(p) for p in self.q1.observation.parameters()} if hp.shared_encoder else set()
        actor = [p for p in self.model.parameters() if id(p) not in encoder]
        return [
            torch.optim.Adam(actor, lr=hp.actor_learning_rate, fused=True),
            torch.optim.Adam(critics, lr=hp.critic_learning_rate, fused=True),
            torch.optim.Adam([self.log_alpha], lr=hp.alpha_learning_rate, fused=True),
        ]


def discrete_sac_critic_target(
    reward: Tensor,
    done: Tensor,
    next_logits: Tensor,
    next_q1_target: Tensor,
    next_q2_target: Tensor,
    alpha: float | Tensor,
    gamma: float,
) -> Tensor:
    """Soft TD target y = r + gamma (1 - done) V(s') (B,) of discrete SAC.

    Christodoulou 2019, Sec. 4: with discrete actions the soft value is an exact expectation,
    V(s') = sum_a pi(a|s') [min(Q1, Q2)(s', a) - alpha log pi(a|s')], with the clipped
    double-Q minimum over the two target critics.
    """
    check_gamma(gamma)
    p, _ = policy_probs(next_logits)
    shape = tuple(p.shape)
    check_shape("next_q1_target", next_q1_target, shape)
    check_shape("next_q2_target", next_q2_target, shape)
    check_shape("reward", reward, shape[:1])
    check_shape("done", done, shape[:1])
    min_q = torch.min(next_q1_target, next_q2_target)  # (B, A)
    # sum_a p (Q - alpha log p) split so that masked actions never form alpha * -inf
    next_value = (p * min_q).sum(-1) + detached(alpha) * entropy(next_logits)  # (B,)
    not_done = 1.0 - done.to(next_value.dtype)
    return (reward + gamma * not_done * next_value).detach()


def discrete_sac_actor_loss(
    logits: Tensor, q1: Tensor, q2: Tensor, alpha: float | Tensor
) -> Tensor:
    """Policy loss E_s sum_a pi(a|s) [alpha log pi(a|s) - min(Q1, Q2)(s, a)] (scalar).

    Christodoulou 2019, Sec. 4: the expectation over actions is exact, so no
    reparameterisation is needed. Q and alpha are detached: only the policy is updated.
    """
    p, _ = policy_probs(logits)
    check_shape("q1", q1, tuple(p.shape))
    check_shape("q2", q2, tuple(p.shape))
    min_q = torch.min(q1, q2).detach()  # (B, A)
    return (-detached(alpha) * entropy(logits) - (p * min_q).sum(-1)).mean()


def discrete_sac_alpha_loss(logits: Tensor, log_alpha: Tensor, target_entropy: float) -> Tensor:
    """Temperature loss -log_alpha * (target_entropy - H(pi)) averaged over states (scalar).

    Christodoulou 2019, Sec. 4 (SAC's automatic tuning, Haarnoja et al. 2018b, with the exact
    discrete entropy), in the log-alpha form of its reference code. The entropy is detached,
    so gradient descent raises alpha while the policy's entropy is below the target.
    """
    if log_alpha.numel() != 1:
        raise ValueError(f"log_alpha must be a scalar tensor, got shape {tuple(log_alpha.shape)}")
    gap = target_entropy - entropy(logits).detach()  # (B,)
    return -(log_alpha.reshape(()) * gap).mean()


def default_target_entropy(n_actions: int, scale: float = 0.98) -> float:
    """Target entropy scale * log(A), a fraction of the uniform policy's entropy.

    Christodoulou 2019 sets 0.98 * -log(1/|A|) (its reference implementation's default);
    CleanRL's discrete SAC uses 0.89. This replaces continuous SAC's -dim(A) heuristic,
    which is meaningless for a categorical policy.
    """
    if n_actions < 1:
        raise ValueError(f"n_actions must be >= 1, got {n_actions}")
    if not 0.0 <= scale <= 1.0:
        raise ValueError(
            f"scale must be in [0, 1] (above 1 the target is unreachable), got {scale}"
        )
    return scale * math.log(n_actions)
