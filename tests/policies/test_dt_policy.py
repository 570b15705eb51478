"""The trained DT as a policy: returns-to-go, the context window, seeding, the horizon guard."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import torch

from activeview.envs.batched import BatchedEnv
from activeview.envs.episodes import select_episodes
from activeview.evaluation.rollout import rollout
from activeview.models.decision_transformer import DecisionTransformer, DTConfig
from activeview.models.encoders import ObservationConfig, TargetEncoderConfig
from activeview.policies.decision_transformer import DecisionTransformerPolicy

T = 10
K = 3
OBSERVATION = ObservationConfig(rgb=None, depth=None, target=TargetEncoderConfig(8, 8))


@pytest.fixture(scope="module")
def model() -> DecisionTransformer:
    torch.manual_seed(0)
    config = DTConfig(context=K, horizon=T, n_layer=1, n_head=2, n_embd=16, dropout=0.0)
    return DecisionTransformer(config, OBSERVATION).eval()


@pytest.fixture
def batches(model, monkeypatch) -> list[dict[str, torch.Tensor]]:
    """Every batch the policy feeds the model, in order (one per step)."""
    seen = []
    forward = model.forward

    def record(batch, **kwargs):
        seen.append({key: value.clone() for key, value in batch.items()})
        return forward(batch, **kwargs)

    monkeypatch.setattr(model, "forward", record)
    return seen


def play(scene_bank, policy, seed: int = 0, n: int = 24, horizon: int = T):
    ids = select_episodes(scene_bank, split="test")[:n]
    env = BatchedEnv(scene_bank, horizon=horizon, images=False)
    return rollout(policy, env, ids, np.random.SeedSequence(seed))


@pytest.mark.parametrize("target_return", [None, 4.5])
def test_the_return_to_go_starts_at_the_target_and_drops_by_each_reward(
    scene_bank, model, batches, target_return
):
    records = play(scene_bank, DecisionTransformerPolicy(model, target_return))
    assert len(batches) == T
    start = T if target_return is None else target_return
    received = np.concatenate(
        [np.zeros((len(records.episode), 1)), np.cumsum(records.reward, axis=1)], axis=1
    )
    for t, batch in enumerate(batches):
        np.testing.assert_allclose(batch["rtg"][:, -1].numpy(), start - received[:, t], atol=1e-5)
    assert records.reward.sum() > 0  # the check saw rewards


def test_the_context_is_the_last_k_steps_with_absolute_timesteps(scene_bank, model, batches):
    records = play(scene_bank, DecisionTransformerPolicy(model))
    n = len(records.episode)
    for t, batch in enumerate(batches):
        length = min(t + 1, K)
        first = t + 1 - length
        assert batch["rtg"].shape == (n, length)
        assert batch["observation"].shape == (n, length, model.config.n_embd)
        expected = torch.arange(first, t + 1).expand(n, length)
        assert torch.equal(batch["timestep"], expected)
        # The actions already taken in the window; the current one is not known yet (0).
        taken = torch.from_numpy(records.action[:, first:t])
        assert torch.equal(batch["action"][:, :-1], taken)
        assert not batch["action"][:, -1].any()
        # The window's returns-to-go are the ones given at those steps.
        previous = [step["rtg"][:, -1] for step in batches[first : t + 1]]
        assert torch.equal(batch["rtg"], torch.stack(previous, dim=1))
        assert "mask" not in batch  # no padding at inference: the window just starts short


def test_greedy_actions_are_the_argmax_whatever_the_seed(scene_bank, model, batches):
    first = play(scene_bank, DecisionTransformerPolicy(model), seed=0)
    second = play(scene_bank, DecisionTransformerPolicy(model), seed=1)
    np.testing.assert_array_equal(first.action, second.action)
    with torch.no_grad():
        for t, batch in enumerate(batches[:T]):
            chosen = DecisionTransformer.forward(model, batch)[:, -1].argmax(dim=-1)
            np.testing.assert_array_equal(first.action[:, t], chosen.numpy())


def test_sampled_actions_repeat_with_the_seed_and_change_without(scene_bank, model):
    def sampled(seed: int) -> np.ndarray:
        return play(scene_bank, DecisionTransformerPolicy(model, temperature=1.0), seed).action

    np.testing.assert_array_equal(sampled(3), sampled(3))
    assert (sampled(3) != sampled(4)).any()
    assert len(np.unique(sampled(3))) > 1  # it explores


def test_a_horizon_beyond_the_model_s_is_refused(scene_bank, model):
    with pytest.raises(ValueError, match=r"trained for horizon T=10.*--horizon <= 10"):
        play(scene_bank, DecisionTransformerPolicy(model), horizon=T + 1)


def test_a_negative_temperature_is_refused(model):
    with pytest.raises(ValueError, match="temperature must be >= 0"):
        DecisionTransformerPolicy(model, temperature=-0.5)


@pytest.mark.parametrize("target_return", [None, 4.5])
def test_decoding_with_the_kv_cache_picks_the_same_actions(scene_bank, model, target_return):
    config = replace(model.config, context=T, n_layer=2)
    torch.manual_seed(1)
    windowed = DecisionTransformer(config, OBSERVATION)
    cached = DecisionTransformer(replace(config, kv_cache=True), OBSERVATION)
    cached.load_state_dict(windowed.state_dict())
    calls = []
    cached.forward = lambda *args, **kwargs: calls.append(args)  # the cache path never calls it
    policies = [DecisionTransformerPolicy(m.eval(), target_return, 1.0) for m in (windowed, cached)]
    first, second = (play(scene_bank, policy, seed=3) for policy in policies)
    np.testing.assert_array_equal(second.action, first.action)
    np.testing.assert_array_equal(second.reward, first.reward)
    assert not calls
    assert len(set(first.action.flatten())) > 1  # sampled: the check saw different actions
