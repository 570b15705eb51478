"""Diagnostics against the Expert and the Oracle, and the RTG curve's summaries."""

import dataclasses

import numpy as np
import pytest

from activeview.envs import BatchedEnv
from activeview.evaluation import rollout
from activeview.evaluation.diagnostics import (
    OracleValues,
    RTGCurve,
    expert_returns,
    pooled_rtg_steps,
    rtg_curve,
    x_expert,
)
from activeview.evaluation.rollout import Rollout
from activeview.policies import ExpertPolicy, OraclePolicy, RandomPolicy, solve_finite_horizon
from activeview.policies.oracle import optimal_values
from activeview.utils.errors import ConfigError

HORIZON = 10


def test_optimal_values_at_each_step_are_the_dp_values_of_the_steps_left():
    rng = np.random.default_rng(0)
    next_state = rng.integers(0, 8, size=(8, 3))
    reward = rng.random(8).round(1)
    value = optimal_values(next_state, reward, horizon=4)
    assert value.shape == (5, 8)
    np.testing.assert_array_equal(value[4], 0.0)
    for t in range(4):
        np.testing.assert_allclose(value[t], solve_finite_horizon(next_state, reward, 4 - t)[0])


def two_state_oracle() -> OracleValues:
    """State 0 (reward 0): action 0 stays, actions 1 and 2 both reach state 1 (reward 1), which
    every action keeps. Over 2 steps the best return from state 0 is 2."""
    next_state = np.array([[0, 1, 1], [1, 1, 1]])
    reward = np.array([0.0, 1.0])
    return OracleValues(
        next_state=next_state,
        reward=reward,
        value=optimal_values(next_state, reward, horizon=2),
        pose_shift=np.zeros(1, dtype=np.int64),
        solved=np.ones(1, dtype=bool),
    )


def episodes(actions: list[list[int]], oracle: OracleValues) -> Rollout:
    action = np.array(actions)
    pose = np.zeros((len(actions), 3), dtype=np.int64)
    for t in range(2):
        pose[:, t + 1] = oracle.next_state[pose[:, t], action[:, t]]
    n = len(actions)
    return Rollout(
        episode=np.zeros(n, dtype=np.int64),
        pose=pose,
        action=action,
        reward=oracle.reward[pose[:, 1:]].astype(np.float32),
        matched_detections=np.zeros((n, 2), np.int16),
        class_detections=np.zeros((n, 2), np.int16),
    )


def test_agreement_counts_any_of_tied_optimal_actions_and_regret_is_the_return_lost():
    oracle = two_state_oracle()
    optimal = episodes([[1, 0], [2, 1]], oracle)  # action 2 ties with 1 at state 0
    assert oracle.agreement(optimal) == 1.0 and oracle.regret(optimal) == 0.0
    late = episodes([[0, 1]], oracle)  # waits one step: the first action is not optimal
    assert oracle.agreement(late) == 0.5
    assert oracle.regret(late) == pytest.approx(1.0)
    np.testing.assert_allclose(oracle.optimal_return(late), [2.0])


def test_the_oracle_agrees_with_itself_and_has_no_regret(scene_bank):
    ids = np.arange(0, len(scene_bank.episodes), 3)
    env = BatchedEnv(scene_bank, horizon=HORIZON, images=False)
    oracle = OracleValues.build(scene_bank, ids, HORIZON)
    optimal = rollout(OraclePolicy(), env, ids, seed=0)
    assert oracle.agreement(optimal) == 1.0
    assert oracle.regret(optimal) == pytest.approx(0.0, abs=1e-5)
    random = rollout(RandomPolicy(), env, ids, seed=0)
    assert oracle.agreement(random) < 1.0 and oracle.regret(random) > 0.0


def test_a_rollout_the_oracle_was_not_solved_for_is_refused(scene_bank):
    env = BatchedEnv(scene_bank, horizon=HORIZON, images=False)
    oracle = OracleValues.build(scene_bank, np.array([0, 1]), HORIZON)
    with pytest.raises(ValueError, match="not solved for"):
        oracle.agreement(rollout(ExpertPolicy(), env, np.array([0, 2]), seed=0))
    short = BatchedEnv(scene_bank, horizon=3, images=False)
    with pytest.raises(ValueError, match="solved for 10 steps"):
        oracle.regret(rollout(ExpertPolicy(), short, np.array([0, 1]), seed=0))


def test_x_expert_is_the_ratio_of_mean_returns():
    assert x_expert(np.array([1.0, 3.0]), np.array([2.0, 2.0])) == 1.0
    assert x_expert(np.array([3.0, 3.0]), np.array([1.0, 3.0])) == 1.5
    assert np.isnan(x_expert(np.array([1.0]), np.array([0.0])))


def test_the_expert_over_itself_is_one(scene_bank):
    ids = np.arange(len(scene_bank.episodes))
    env = BatchedEnv(scene_bank, horizon=HORIZON, images=False)
    returns = rollout(ExpertPolicy(), env, ids, seed=0).total_reward
    np.testing.assert_array_equal(expert_returns(scene_bank, ids, HORIZON), returns)
    assert x_expert(returns, expert_returns(scene_bank, ids, HORIZON)) == 1.0


def curve_of(means: np.ndarray, episodes: int = 40) -> RTGCurve:
    """A curve whose targets pay ``means`` on average over episodes of widely varying
    difficulty, each target's returns the same episodes' shifted by one constant."""
    difficulty = np.random.default_rng(0).uniform(0.0, 6.0, size=episodes)
    difficulty -= difficulty.mean()
    targets = 2.0 * np.arange(1, len(means) + 1)
    return RTGCurve(targets, means[:, None] + difficulty[None], expert_reward_mean=2.0)


def test_the_rtg_summaries_tell_a_steered_policy_from_an_unsteered_one():
    steered = curve_of(np.array([1.0, 2.0, 2.5, 4.0]))
    np.testing.assert_allclose(steered.reward_mean, [1.0, 2.0, 2.5, 4.0])
    assert steered.spearman == pytest.approx(1.0)
    assert steered.slope == pytest.approx(np.polyfit(steered.targets, steered.reward_mean, 1)[0])
    assert steered.spread == pytest.approx(3.0)
    flat = RTGCurve(np.array([2.0, 4.0, 6.0, 8.0]), np.full((4, 3), 1.7), expert_reward_mean=2.0)
    assert (flat.spearman, flat.slope, flat.spread) == (0.0, 0.0, 0.0)
    assert steered.best_target == 8.0 and flat.best_target == 2.0  # the first of equals
    metrics = flat.metrics()
    assert {key: metrics[key] for key in list(metrics)[:7]} == {
        "rtg/val_reward_2": pytest.approx(1.7),
        "rtg/val_reward_4": pytest.approx(1.7),
        "rtg/val_reward_6": pytest.approx(1.7),
        "rtg/val_reward_8": pytest.approx(1.7),
        "rtg/spearman": 0.0,
        "rtg/slope": 0.0,
        "rtg/spread": 0.0,
    }
    assert metrics["rtg/step_4_6"] == metrics["rtg/rise_high"] == metrics["rtg/drops"] == 0.0


def test_rtg_steps_are_paired_so_episode_difficulty_cancels_and_drops_beyond_noise_count():
    curve = curve_of(np.array([1.0, 2.0, 1.9, 1.5]))
    # Every episode pays exactly +1.0, -0.1 and -0.4 more than at the target before: the
    # paired intervals are points, though each target's returns spread over 6 units.
    steps = curve.steps
    assert [s.point for s in steps] == pytest.approx([1.0, -0.1, -0.4])
    bounds = [(s.low, s.high) for s in steps]
    np.testing.assert_allclose(bounds, [[1.0, 1.0], [-0.1, -0.1], [-0.4, -0.4]])
    metrics = curve.metrics()
    assert metrics["rtg/step_4_6"] == pytest.approx(-0.1)
    assert metrics["rtg/step_6_8_high"] == pytest.approx(-0.4)
    assert metrics["rtg/rise"] == metrics["rtg/rise_low"] == pytest.approx(0.5)
    assert metrics["rtg/drops"] == 2.0
    noisy = RTGCurve(
        np.array([2.0, 4.0]),
        np.stack([np.zeros(100), np.random.default_rng(1).normal(0.0, 1.0, 100)]),
        expert_reward_mean=1.0,
    )
    (step,) = noisy.steps
    assert step.low < 0 < step.high and noisy.metrics()["rtg/drops"] == 0.0  # within noise
    again = RTGCurve(noisy.targets, noisy.returns.copy(), expert_reward_mean=1.0)
    assert again.steps == (step,)  # seeded: the same interval every time
    assert noisy.format().splitlines()[-1].startswith(f"rise 2 -> 4: {step.text(signed=True)}")


def test_pooled_rtg_steps_draw_fits_then_episodes_and_need_the_same_episodes():
    ids = np.arange(40)
    steep = dataclasses.replace(curve_of(np.array([1.0, 2.0])), episode_ids=ids)
    shallow = dataclasses.replace(curve_of(np.array([1.0, 1.5])), episode_ids=ids)
    (step,), rise = pooled_rtg_steps([steep, shallow])
    # Each fit's episodes all step by +1.0 or +0.5: resampling the two fits gives 0.5 to 1.0.
    assert step.point == pytest.approx(0.75) and step.n_runs == 2
    assert (step.low, step.high) == pytest.approx((0.5, 1.0)) and rise == step
    (alone,), _ = pooled_rtg_steps([steep])
    assert (alone.low, alone.high) == pytest.approx((1.0, 1.0))
    other_episodes = dataclasses.replace(shallow, episode_ids=ids + 1)
    with pytest.raises(ConfigError, match="the same targets and episodes"):
        pooled_rtg_steps([steep, other_episodes])
    other_targets = dataclasses.replace(shallow, targets=np.array([2.0, 6.0]))
    with pytest.raises(ConfigError, match="the same targets and episodes"):
        pooled_rtg_steps([steep, other_targets])


def test_a_single_target_curve_has_no_steps():
    single = RTGCurve(np.array([10.0]), np.ones((1, 5)), expert_reward_mean=1.0)
    assert single.steps == () and single.rise is None and "rtg/drops" not in single.metrics()
    assert single.format().splitlines()[1].split()[:2] == ["10", "1.00"]


def test_the_rtg_curve_rolls_out_one_policy_per_target_on_the_same_episodes(scene_bank):
    ids = np.arange(0, len(scene_bank.episodes), 2)
    env = BatchedEnv(scene_bank, horizon=HORIZON, images=False)
    asked = []

    def policy_for(target: float):
        asked.append(target)
        return ExpertPolicy() if target > 5 else RandomPolicy()

    curve = rtg_curve(policy_for, env, ids, [2.0, 10.0], seed=0, batch_size=7)
    assert asked == [2.0, 10.0] and curve.returns.shape == (2, len(ids))
    np.testing.assert_array_equal(curve.episode_ids, ids)
    expert = expert_returns(scene_bank, ids, HORIZON).mean()
    assert curve.expert_reward_mean == pytest.approx(expert)
    assert curve.reward_mean[1] == pytest.approx(expert)  # batches of 7 change nothing
    assert curve.reward_mean[0] < expert
