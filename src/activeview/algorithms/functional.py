"""Tensor maths shared by the Markov baselines: TD errors, policy entropy, target updates.

Pure functions, so the Lightning modules stay thin and the maths is tested on hand-computed
batches. Shapes: B batch, A discrete actions (7 here), T the fixed horizon. ``done`` is 1 at the
last step of an episode: the return ends at T, so there is nothing to bootstrap from, even though
the episode ends by time rather than by a terminal state. Targets are returned detached
(semi-gradient TD). ``alpha`` may be a float or a tensor such as ``log_alpha.exp()``; it is
detached wherever it only weights a loss. Each algorithm's own losses sit in its module.
"""

from __future__ import annotations

from typing import Literal

import torch
import torch.nn.functional as F
from torch import Tensor, nn

TDKind = Literal["huber", "mse"]


def check_gamma(gamma: float) -> None:
    if not 0.0 <= gamma <= 1.0:
        raise ValueError(f"gamma must be in [0, 1], got {gamma}")


def check_shape(name: str, x: Tensor, shape: tuple[int, ...]) -> None:
    if tuple(x.shape) != shape:
        raise ValueError(f"{name} must have shape {shape}, got {tuple(x.shape)}")


def check_q(name: str, q: Tensor) -> None:
    if q.dim() != 2:
        raise ValueError(f"{name} must have shape (B, A), got {tuple(q.shape)}")


def detached(alpha: float | Tensor) -> float | Tensor:
    return alpha.detach() if isinstance(alpha, Tensor) else alpha


def taken_q(q: Tensor, action: Tensor) -> Tensor:
    """Q(s, a) of the taken actions: (B, A), (B,) -> (B,)."""
    check_q("q", q)
    check_shape("action", action, q.shape[:1])
    return q.gather(1, action.long().unsqueeze(1)).squeeze(1)


def policy_probs(logits: Tensor) -> tuple[Tensor, Tensor]:
    """Probabilities and log-probabilities (B, A) of a categorical policy.

    The log-probabilities are clamped to the dtype's lowest finite value so that actions
    masked with -inf logits give p * log p = 0 instead of 0 * -inf = NaN (as torch's
    Categorical does).
    """
    check_q("logits", logits)
    log_p = torch.log_softmax(logits, dim=-1).clamp(min=torch.finfo(logits.dtype).min)
    return log_p.exp(), log_p


def entropy(logits: Tensor) -> Tensor:
    """Entropy H(pi) = -sum_a pi(a) log pi(a) (B,) of the categorical policy softmax(logits)."""
    p, log_p = policy_probs(logits)
    return -(p * log_p).sum(-1)


def td_loss(q: Tensor, action: Tensor, target: Tensor, kind: TDKind = "huber") -> Tensor:
    """Mean TD error of Q(s, a) (B, A) at the taken actions against ``target`` (B,).

    ``huber`` is the smooth L1 loss with delta 1, DQN's error clipping (Mnih et al. 2015);
    ``mse`` the squared error. The target is detached.
    """
    q_taken = taken_q(q, action)  # (B,)
    check_shape("target", target, tuple(q_taken.shape))
    if kind == "huber":
        return F.smooth_l1_loss(q_taken, target.detach())
    if kind == "mse":
        return F.mse_loss(q_taken, target.detach())
    raise ValueError(f"kind must be 'huber' or 'mse', got {kind!r}")


@torch.no_grad()
def soft_update(target: nn.Module, online: nn.Module, tau: float) -> None:
    """Polyak averaging target <- (1 - tau) target + tau online, in place.

    Lillicrap et al. 2016 (as in SAC's target critics). Floating-point buffers such as batch
    norm statistics are averaged too; integer buffers (batch norm's step counter) cannot be
    averaged and are left as they are.
    """
    if not 0.0 <= tau <= 1.0:
        raise ValueError(f"tau must be in [0, 1], got {tau}")
    target_items = [*target.named_parameters(), *target.named_buffers()]
    online_items = [*online.named_parameters(), *online.named_buffers()]
    if [(n, x.shape) for n, x in target_items] != [(n, x.shape) for n, x in online_items]:
        raise ValueError("target and online must have the same parameters and buffers")
    for (_, t), (_, o) in zip(target_items, online_items, strict=True):
        if t.is_floating_point():
            t.lerp_(o, tau)
