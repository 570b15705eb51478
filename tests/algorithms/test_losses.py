"""The Markov baselines' losses on tiny hand-computed batches (expected values in comments)."""

from __future__ import annotations

import math

import pytest
import torch
from torch import nn

from activeview.algorithms.cql import cql_regularizer
from activeview.algorithms.dqn import dqn_targets
from activeview.algorithms.functional import entropy, soft_update, td_loss
from activeview.algorithms.reinforce import discounted_returns_to_go, reinforce_loss
from activeview.algorithms.sac import (
    default_target_entropy,
    discrete_sac_actor_loss,
    discrete_sac_alpha_loss,
    discrete_sac_critic_target,
)

LN3 = math.log(3.0)
# softmax([0, ln 3]) = [1/4, 3/4]; its entropy -(1/4 ln 1/4 + 3/4 ln 3/4) = ln 4 - 3/4 ln 3
H_QUARTER = math.log(4.0) - 0.75 * LN3


def t(*rows: object) -> torch.Tensor:
    return torch.tensor(rows, dtype=torch.float64)


# --- DQN ---------------------------------------------------------------------------------------

# next state 0: target argmax is action 1 (3), online argmax is action 0 (target value 1)
NEXT_Q_TARGET = t([1.0, 3.0], [2.0, 0.0])
NEXT_Q_ONLINE = t([5.0, 0.0], [0.0, 1.0])
REWARD = t(0.5, 1.0)
DONE = torch.tensor([False, True])


def test_dqn_targets_bootstrap_the_target_max_and_stop_at_done() -> None:
    y = dqn_targets(REWARD, DONE, NEXT_Q_TARGET, gamma=0.9)
    # 0.5 + 0.9 * max(1, 3); the done state keeps only its reward
    torch.testing.assert_close(y, t(0.5 + 0.9 * 3.0, 1.0))


def test_double_dqn_takes_the_online_argmax_at_target_values() -> None:
    dqn = dqn_targets(REWARD, DONE, NEXT_Q_TARGET, gamma=0.9)
    double = dqn_targets(REWARD, DONE, NEXT_Q_TARGET, gamma=0.9, next_q_online=NEXT_Q_ONLINE)
    torch.testing.assert_close(double, t(0.5 + 0.9 * 1.0, 1.0))
    assert double[0] != dqn[0]


def test_done_masks_the_bootstrap_whatever_the_next_q() -> None:
    done = torch.ones(2)
    y = dqn_targets(REWARD, done, NEXT_Q_TARGET * 100, gamma=1.0)
    torch.testing.assert_close(y, REWARD)


def test_dqn_targets_carry_no_gradient() -> None:
    next_q = NEXT_Q_TARGET.clone().requires_grad_()
    assert not dqn_targets(REWARD, DONE, next_q, gamma=0.9).requires_grad


@pytest.mark.parametrize(("kind", "expected"), [("mse", 2.125), ("huber", 0.8125)])
def test_td_loss_at_the_taken_actions(kind: str, expected: float) -> None:
    q = t([1.0, 2.0], [3.0, 0.0])
    # Q(s, a) = [2, 3] against [2.5, 1]: errors -0.5 and 2
    # mse (0.25 + 4) / 2; huber (0.5 * 0.25 + (2 - 0.5)) / 2
    loss = td_loss(q, torch.tensor([1, 0]), t(2.5, 1.0), kind=kind)
    assert loss.item() == pytest.approx(expected)


# --- CQL ---------------------------------------------------------------------------------------


def test_cql_regularizer_value_and_gradient() -> None:
    q = t([0.0, LN3], [1.0, 1.0]).requires_grad_()
    action = torch.tensor([0, 1])
    # state 0: ln(1 + 3) - 0; state 1: ln(2e) - 1 = ln 2; mean 1.5 ln 2, times alpha 2
    reg = cql_regularizer(q, action, alpha=2.0)
    assert reg.item() == pytest.approx(3.0 * math.log(2.0))
    reg.backward()
    # alpha * (softmax - onehot) / B
    expected = t([0.25 - 1.0, 0.75], [0.5, 0.5 - 1.0]) * 2.0 / 2
    torch.testing.assert_close(q.grad, expected)


def test_cql_regularizer_is_log_a_for_equal_q_and_never_negative() -> None:
    n_actions = 7
    equal = torch.full((3, n_actions), 2.5)
    action = torch.tensor([0, 3, 6])
    assert cql_regularizer(equal, action).item() == pytest.approx(math.log(n_actions))
    q = torch.randn(64, n_actions, generator=torch.Generator().manual_seed(0)) * 10
    per_state = [
        cql_regularizer(q[i : i + 1], torch.tensor([a])) for i in range(64) for a in (0, 6)
    ]
    assert min(r.item() for r in per_state) >= 0.0


# --- Discrete SAC ------------------------------------------------------------------------------


def test_entropy_values_and_masked_actions() -> None:
    torch.testing.assert_close(entropy(t([0.0, LN3], [0.0, 0.0])), t(H_QUARTER, math.log(2.0)))
    masked = torch.tensor([[0.0, -math.inf, 1.0]], requires_grad=True)
    h = entropy(masked)
    h.sum().backward()
    assert torch.isfinite(h).all()
    assert torch.isfinite(masked.grad).all()
    assert h.item() == pytest.approx(entropy(torch.tensor([[0.0, 1.0]])).item())


def test_discrete_sac_critic_target() -> None:
    logits = t([0.0, LN3], [0.0, 0.0])
    q1 = t([1.0, 2.0], [5.0, 5.0])
    q2 = t([2.0, 1.0], [5.0, 5.0])
    # state 0: pi = [1/4, 3/4], min Q = [1, 1], V = 1 + alpha H; state 1 is done
    y = discrete_sac_critic_target(t(1.0, 0.3), t(0.0, 1.0), logits, q1, q2, alpha=0.5, gamma=0.9)
    torch.testing.assert_close(y, t(1.0 + 0.9 * (1.0 + 0.5 * H_QUARTER), 0.3))


def test_discrete_sac_actor_loss_value_and_no_gradient_into_q() -> None:
    logits = t([0.0, LN3]).requires_grad_()
    q1 = t([1.0, 2.0]).requires_grad_()
    q2 = t([3.0, 0.0]).requires_grad_()
    log_alpha = torch.tensor(math.log(0.5), dtype=torch.float64, requires_grad=True)
    # min Q = [1, 0]: sum pi (alpha log pi - Q) = -alpha H - 1/4
    loss = discrete_sac_actor_loss(logits, q1, q2, alpha=log_alpha.exp())
    assert loss.item() == pytest.approx(-0.5 * H_QUARTER - 0.25)
    loss.backward()
    assert q1.grad is None and q2.grad is None and log_alpha.grad is None
    assert logits.grad is not None and logits.grad.abs().sum() > 0


@pytest.mark.parametrize(("target", "alpha_rises"), [(0.9 * math.log(2.0), True), (0.1, False)])
def test_alpha_moves_toward_the_target_entropy(target: float, alpha_rises: bool) -> None:
    logits = t([0.0, LN3])  # entropy 0.562, below 0.9 ln 2 = 0.624 and above 0.1
    log_alpha = torch.zeros((), dtype=torch.float64, requires_grad=True)
    loss = discrete_sac_alpha_loss(logits, log_alpha, target)
    assert loss.item() == pytest.approx(0.0)  # log_alpha = 0
    loss.backward()
    assert log_alpha.grad.item() == pytest.approx(H_QUARTER - target)
    descended = log_alpha - 0.1 * log_alpha.grad  # one gradient-descent step
    assert (descended.item() > 0) == alpha_rises


def test_default_target_entropy_is_a_fraction_of_the_uniform_entropy() -> None:
    assert default_target_entropy(7) == pytest.approx(0.98 * math.log(7))
    assert default_target_entropy(7, scale=1.0) == pytest.approx(entropy(torch.zeros(1, 7)).item())


# --- REINFORCE ---------------------------------------------------------------------------------


def test_discounted_returns_to_go_are_discounted_suffix_sums() -> None:
    # gamma 0.5: [1 + 0.5 * 2 + 0.25 * 4, 2 + 0.5 * 4, 4]
    rewards = t([1.0, 2.0, 4.0])
    torch.testing.assert_close(discounted_returns_to_go(rewards, 0.5), t([3.0, 4.0, 4.0]))
    torch.testing.assert_close(discounted_returns_to_go(rewards, 0.0), rewards)


@pytest.mark.parametrize(
    ("baseline", "expected"),
    [
        ("none", [[-3.0 / 6, -4.0 / 6, -4.0 / 6], [0.0, 0.0, 0.0]]),
        # the per-step batch mean [1.5, 2, 2] is subtracted
        ("per_step_mean", [[-1.5 / 6, -2.0 / 6, -2.0 / 6], [1.5 / 6, 2.0 / 6, 2.0 / 6]]),
    ],
)
def test_reinforce_weights_log_probs_by_returns_to_go(
    baseline: str, expected: list[list[float]]
) -> None:
    # d loss / d log_prob = -(G - b) / (B T); G = [[3, 4, 4], [0, 0, 0]] for gamma 0.5
    reward = t([1.0, 2.0, 4.0], [0.0, 0.0, 0.0])
    log_prob = torch.zeros(2, 3, dtype=torch.float64, requires_grad=True)
    reinforce_loss(log_prob, reward, gamma=0.5, baseline=baseline).backward()
    torch.testing.assert_close(log_prob.grad, torch.tensor(expected, dtype=torch.float64))


@pytest.mark.parametrize(("baseline", "expected"), [("none", 0.25), ("mean", 0.125)])
def test_reinforce_gradient_on_a_one_step_softmax_bandit(baseline: str, expected: float) -> None:
    # pi = softmax(theta) = [1/3, 2/3]; actions [0, 1] with rewards [1, 0.5]
    # grad = -(1/B) sum_b (r_b - b)(onehot(a_b) - pi)
    # none: -(1/2)(1 [2/3, -2/3] + 0.5 [-1/3, 1/3]) = [-1/4, 1/4]
    # mean (b = 0.75): -(1/2)(0.25 [2/3, -2/3] - 0.25 [-1/3, 1/3]) = [-1/8, 1/8]
    theta = torch.tensor([0.0, math.log(2.0)], dtype=torch.float64, requires_grad=True)
    log_prob = torch.log_softmax(theta, dim=0)[torch.tensor([0, 1])].unsqueeze(1)  # (B, T=1)
    reinforce_loss(log_prob, t([1.0], [0.5]), gamma=0.99, baseline=baseline).backward()
    torch.testing.assert_close(theta.grad, t(-expected, expected))


def test_reinforce_normalize_scales_advantages_to_unit_std() -> None:
    # mean-baselined advantages [0.25, -0.25] have std 0.25: normalised to [1, -1]
    log_prob = torch.zeros(2, 1, dtype=torch.float64, requires_grad=True)
    reinforce_loss(log_prob, t([1.0], [0.5]), 1.0, baseline="mean", normalize=True).backward()
    torch.testing.assert_close(log_prob.grad, t([-0.5], [0.5]), rtol=0, atol=1e-6)


# --- Polyak averaging --------------------------------------------------------------------------


def _nets() -> tuple[nn.Module, nn.Module]:
    torch.manual_seed(0)
    target, online = (nn.Sequential(nn.Linear(3, 2), nn.BatchNorm1d(2)) for _ in range(2))
    online(torch.randn(4, 3))  # moves the batch norm statistics and step counter
    return target, online


def _flat(net: nn.Module) -> list[torch.Tensor]:
    """Parameters and floating buffers: the state that is averaged."""
    return [x.clone() for x in (*net.parameters(), *net.buffers()) if x.is_floating_point()]


def test_soft_update_tau_one_copies_and_zero_keeps() -> None:
    target, online = _nets()
    before = _flat(target)
    soft_update(target, online, tau=0.0)
    assert all(torch.equal(a, b) for a, b in zip(_flat(target), before, strict=True))
    soft_update(target, online, tau=1.0)
    assert all(torch.equal(a, b) for a, b in zip(_flat(target), _flat(online), strict=True))


def test_soft_update_interpolates() -> None:
    target, online = _nets()
    w_target, w_online = target[0].weight.clone(), online[0].weight.clone()
    soft_update(target, online, tau=0.25)
    torch.testing.assert_close(target[0].weight, 0.75 * w_target + 0.25 * w_online)


# --- Argument checks ---------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: dqn_targets(REWARD, DONE, NEXT_Q_TARGET, gamma=1.5), "gamma"),
        (lambda: dqn_targets(t(1.0), DONE, NEXT_Q_TARGET, gamma=0.9), "reward"),
        (lambda: dqn_targets(REWARD, DONE, NEXT_Q_TARGET, 0.9, NEXT_Q_ONLINE[:1]), "online"),
        (lambda: td_loss(NEXT_Q_TARGET, torch.tensor([0, 1]), REWARD, kind="l1"), "kind"),
        (lambda: td_loss(NEXT_Q_TARGET, torch.tensor([0]), REWARD), "action"),
        (lambda: cql_regularizer(t(1.0, 2.0), torch.tensor([0, 1])), r"\(B, A\)"),
        (lambda: reinforce_loss(torch.zeros(2, 3), torch.zeros(2, 3), 0.9, "max"), "baseline"),
        (lambda: reinforce_loss(torch.zeros(2, 2), torch.zeros(2, 3), 0.9), "log_prob"),
        (lambda: reinforce_loss(torch.zeros(2, 3), torch.zeros(2, 3), -0.1), "gamma"),
        (lambda: discrete_sac_alpha_loss(NEXT_Q_TARGET, torch.zeros(2), 0.5), "log_alpha"),
        (lambda: default_target_entropy(7, scale=1.5), "scale"),
        (lambda: soft_update(nn.Linear(2, 2), nn.Linear(2, 3), 0.5), "same parameters"),
        (lambda: soft_update(nn.Linear(2, 2), nn.Linear(2, 2), 2.0), "tau"),
    ],
)
def test_bad_arguments_raise(call: object, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        call()
