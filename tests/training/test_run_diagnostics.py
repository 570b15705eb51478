"""Diagnostics of a run: the sampler's ESS, validation's references, the RTG curve in MLflow."""

import numpy as np
import pytest

from activeview.cli.main import main
from activeview.envs import BatchedEnv
from activeview.evaluation import rollout
from activeview.policies import ExpertPolicy, OraclePolicy
from activeview.tracking import find_runs
from activeview.training.buffer import Trajectories, effective_sample_size
from activeview.training.diagnostics import (
    DiagnosticsConfig,
    ValidationReference,
    coverage_metrics,
    sampler_metrics,
)

DIAGNOSTICS = (
    "data/sampler_ess",
    "data/sampler_ess_fraction",
    "data/failed_draw_share",
    "data/rollout_draw_share",
    "data/pose_coverage",
    "data/distinct_states",
    "data/state_share",
    "val/x_expert",
    "val/oracle_agreement",
    "val/regret",
    "train_plans/x_expert",
    "train_plans/reward_mean",
    "generalisation_gap",
)
RTG = ("rtg/spearman", "rtg/slope", "rtg/spread")


def test_the_effective_sample_size_of_known_weights():
    assert effective_sample_size(np.full(8, 1 / 8)) == pytest.approx(8.0)
    assert effective_sample_size(np.eye(5)[2]) == pytest.approx(1.0)
    assert effective_sample_size(np.array([1.0, 1.0, 0.0, 0.0])) == pytest.approx(2.0)
    assert effective_sample_size(np.array([3.0, 1.0])) == pytest.approx(1 / (0.75**2 + 0.25**2))
    for bad in (np.zeros(3), np.array([1.0, -1.0]), np.zeros(0), np.array([np.nan])):
        with pytest.raises(ValueError):
            effective_sample_size(bad)


def test_sampler_metrics_weigh_the_failed_trajectories_draws():
    reward = np.array([[0.0, 0.1], [0.5, 0.5], [1.0, 1.0], [0.2, 0.2]], np.float32)
    trajectories = Trajectories(
        episode=np.arange(4),
        slot=np.zeros(4, np.int64),
        pose=np.zeros((4, 3), np.int64),
        action=np.zeros((4, 2), np.int64),
        reward=reward,
    )  # returns 0.1, 1.0, 2.0, 0.4: the first and last failed
    online = np.array([False, False, True, True])  # the last two the student's
    metrics = sampler_metrics(trajectories, np.array([0.1, 0.2, 0.3, 0.4]), online)
    assert metrics["data/failed_draw_share"] == pytest.approx(0.5)
    assert metrics["data/rollout_draw_share"] == pytest.approx(0.7)
    assert metrics["data/sampler_ess"] == pytest.approx(1 / 0.3)
    assert metrics["data/sampler_ess_fraction"] == pytest.approx(1 / 1.2)


def test_coverage_counts_the_distinct_poses_and_states_of_the_buffer(scene_bank):
    plan = scene_bank.plan_poses(0)
    a, b, c, d = range(plan.start, plan.start + 4)
    trajectories = Trajectories(
        episode=np.zeros(3, np.int64),
        slot=np.array([0, 0, 1]),
        pose=np.array([[a, b, c], [a, b, d], [a, a, a]]),
        action=np.zeros((3, 2), np.int64),
        reward=np.zeros((3, 2), np.float32),
    )
    metrics = coverage_metrics(trajectories, scene_bank)
    assert metrics["data/pose_coverage"] == pytest.approx(4 / (plan.stop - plan.start))
    # Acted from: (0, a), (0, b) twice over, and (1, a) twice: 3 states in 6 steps.
    assert metrics["data/distinct_states"] == 3.0
    assert metrics["data/state_share"] == pytest.approx(0.5)


def test_start_distance_is_the_mean_distance_acted_from_the_start(scene_bank):
    plan = scene_bank.plan_poses(0)
    a = plan.start
    xy = scene_bank.pose_xy[plan]
    far = plan.start + int(np.linalg.norm(xy - xy[0], axis=1).argmax())
    trajectories = Trajectories(
        episode=np.zeros(2, np.int64),
        slot=np.zeros(2, np.int64),
        pose=np.array([[a, far, far], [a, a, far]]),
        action=np.zeros((2, 2), np.int64),
        reward=np.zeros((2, 2), np.float32),
    )
    step = float(np.linalg.norm(scene_bank.pose_xy[far] - scene_bank.pose_xy[a]))
    assert step > 0
    # Acted from: a, far (first trajectory), a, a (second); the last arrivals are not acted from.
    assert coverage_metrics(trajectories, scene_bank)["data/start_distance"] == pytest.approx(
        step / 4
    )


def test_the_expert_scores_one_and_the_oracle_agrees_with_itself(scene_bank):
    val = np.arange(0, len(scene_bank.episodes), 4)
    train_pool = np.arange(1, len(scene_bank.episodes), 4)
    reference = ValidationReference.build(scene_bank, val, train_pool, horizon=10, seed=0)
    assert len(reference.train_ids) == len(val) and set(reference.train_ids) <= set(train_pool)
    again = ValidationReference.build(scene_bank, val, train_pool, horizon=10, seed=0)
    np.testing.assert_array_equal(again.train_ids, reference.train_ids)

    env = BatchedEnv(scene_bank, horizon=10, images=False)
    expert = reference.metrics(
        rollout(ExpertPolicy(), env, val, 0), rollout(ExpertPolicy(), env, reference.train_ids, 0)
    )
    assert expert["val/x_expert"] == 1.0 and expert["train_plans/x_expert"] == 1.0
    assert expert["generalisation_gap"] == 0.0
    oracle = reference.metrics(
        rollout(OraclePolicy(), env, val, 0), rollout(OraclePolicy(), env, reference.train_ids, 0)
    )
    assert oracle["val/oracle_agreement"] == 1.0
    assert oracle["val/regret"] == pytest.approx(0.0, abs=1e-5)
    assert oracle["val/x_expert"] >= 1.0 and expert["val/regret"] >= 0.0


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"rtg_targets": (4.0, 2.0)}, "rtg_targets must be finite and increasing"),
        ({"rtg_targets": (2.0, float("inf"))}, "rtg_targets must be finite and increasing"),
        ({"rtg_every_n_epochs": -1}, "rtg_every_n_epochs must be >= 0"),
    ],
)
def test_a_bad_diagnostics_key_is_named(kwargs, message):
    with pytest.raises(ValueError, match=message):
        DiagnosticsConfig(**kwargs)


def test_a_tiny_fit_logs_every_diagnostic_and_the_rtg_curve_with_its_figure(
    tiny_dataset, mlflow_root, tiny_args, target_only
):
    grid = ["--diagnostics.rtg_targets", "[2, 6, 10]", "--diagnostics.rtg_every_n_epochs", "2"]
    assert main(["fit", *tiny_args(tiny_dataset, mlflow_root), *target_only, *grid]) == 0
    curve = ("rtg/val_reward_2", "rtg/val_reward_6", "rtg/val_reward_10")
    (run,) = find_runs(
        f"sqlite:///{mlflow_root / 'mlflow.db'}",
        "tiny",
        metric_keys=[*DIAGNOSTICS, *curve, *RTG],
    )
    assert set(DIAGNOSTICS + curve + RTG) <= set(run.metrics)
    assert not any(key.startswith("rtg/val_reward_") and key not in curve for key in run.metrics)
    # Three epochs: the sampler's figures each epoch, the curve after epoch 2 and at the end.
    assert len(run.history["data/sampler_ess"]) == 3
    assert all(len(run.history[key]) == 2 for key in (*curve, *RTG))
    ess = run.metrics["data/sampler_ess"]
    assert 1.0 <= ess <= 64 and run.metrics["data/sampler_ess_fraction"] == pytest.approx(ess / 64)
    assert 0.0 <= run.metrics["val/oracle_agreement"] <= 1.0 and run.metrics["val/regret"] >= 0.0
    gap = run.metrics["train_plans/x_expert"] - run.metrics["val/x_expert"]
    assert run.metrics["generalisation_gap"] == pytest.approx(gap, rel=1e-5)
    assert "figures/val_rtg_curve.png" in run.artifacts


def test_select_target_return_evaluates_each_checkpoint_at_its_best_validation_target(
    tiny_dataset, mlflow_root, tiny_args, target_only
):
    grid = ["--diagnostics.rtg_targets", "[1, 3]", "--evaluation.select_target_return", "true"]
    assert main(["fit", *tiny_args(tiny_dataset, mlflow_root), *target_only, *grid]) == 0
    keys = ["selected_target_return", "selected_target_return_offline"]
    (run,) = find_runs(f"sqlite:///{mlflow_root / 'mlflow.db'}", "tiny", metric_keys=keys)
    # Among the grid and the trained target, T = 10 (tiny.yaml sets no model.target_return).
    assert {run.metrics[key] for key in keys} <= {1.0, 3.0, 10.0}
