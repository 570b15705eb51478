"""The DT's levers beyond the paper: view augmentation, the learned entropy temperature
(model.target_entropy) and the online rollouts' exploration return (online.target_return)."""

from __future__ import annotations

import itertools
import math

import pytest
import torch

import activeview.algorithms.dt as dt_module
import activeview.training.online as online_module
from activeview.algorithms.dqn import DQNModule
from activeview.algorithms.dt import DecisionTransformerModule, relabel_returns
from activeview.cli.fit import fit
from activeview.models.decision_transformer import DTConfig
from activeview.models.encoders import TARGET_FEATURES, ObservationConfig, TargetEncoderConfig
from activeview.models.q_network import QNetworkConfig
from activeview.training.augmentation import AugmentationConfig
from activeview.training.checkpoints import load_module
from activeview.training.online import OnlineConfig
from activeview.utils.errors import ConfigError
from activeview.world.catalog import N_ACTIONS

HALF_LOG_7 = 0.5 * math.log(N_ACTIONS)


def target_only_module(**kwargs) -> DecisionTransformerModule:
    observation = ObservationConfig(rgb=None, depth=None, target=TargetEncoderConfig(8, 8))
    dt = DTConfig(context=3, horizon=10, n_layer=1, n_head=2, n_embd=16, dropout=0.0)
    return DecisionTransformerModule(dt=dt, observation=observation, **kwargs)


def window_batch(n: int = 4, k: int = 3) -> dict[str, torch.Tensor]:
    generator = torch.Generator().manual_seed(0)
    return {
        "target": torch.rand(n, k, TARGET_FEATURES, generator=generator),
        "target_class": torch.randint(0, 5, (n, k), generator=generator),
        "rtg": torch.rand(n, k, generator=generator) * 10,
        "timestep": torch.arange(k).expand(n, k),
        "action": torch.randint(0, N_ACTIONS, (n, k), generator=generator),
        "mask": torch.ones(n, k, dtype=torch.bool),
    }


def temperature_after_steps(logits: torch.Tensor, steps: int = 20) -> list[float]:
    """alpha after each of ``steps`` optimiser steps of a module whose policy outputs
    ``logits`` at every step (its entropy stays fixed)."""
    module = target_only_module(
        entropy_weight=0.1, target_entropy=HALF_LOG_7, temperature_learning_rate=0.05
    )
    module.log = lambda *args, **kwargs: None
    module.log_dict = lambda *args, **kwargs: None
    batch = window_batch()
    module.model.forward = lambda batch: logits.expand(*batch["action"].shape, N_ACTIONS)
    optimizer = module.configure_optimizers()["optimizer"]
    alphas = []
    for _ in range(steps):
        optimizer.zero_grad()
        module.training_step(batch, 0).backward()
        optimizer.step()
        alphas.append(float(module.entropy_lambda))
    return alphas


def test_the_learned_temperature_rises_below_the_target_entropy_and_falls_above():
    peaked = torch.tensor([8.0] + [0.0] * (N_ACTIONS - 1))  # entropy ~0.01 nats
    uniform = torch.zeros(N_ACTIONS)  # entropy log 7, the maximum
    rising, falling = temperature_after_steps(peaked), temperature_after_steps(uniform)
    assert rising[-1] > 0.1 * 1.5 and all(b > a for a, b in itertools.pairwise(rising))
    assert falling[-1] < 0.1 / 1.5 and all(b < a for a, b in itertools.pairwise(falling))


def test_the_policy_loss_weighs_the_entropy_by_alpha_and_alpha_has_its_own_learning_rate():
    module = target_only_module(entropy_weight=0.2, target_entropy=HALF_LOG_7)
    logged = {}
    module.log = lambda name, value, **kwargs: logged.update({name: value})
    module.log_dict = lambda metrics, **kwargs: logged.update(metrics)
    module.online = True  # the learned alpha replaces online_entropy_weight (0) too
    loss = module.training_step(window_batch(), 0)
    entropy, cross_entropy = logged["train/entropy"], logged["train/cross_entropy"]
    torch.testing.assert_close(logged["train/loss"], cross_entropy - 0.2 * entropy)
    torch.testing.assert_close(loss, logged["train/loss"] + 0.2 * (entropy - HALF_LOG_7))
    torch.testing.assert_close(logged["train/entropy_temperature"], torch.tensor(0.2))
    (group,) = [
        g for g in module.configure_optimizers()["optimizer"].param_groups
        if any(p is module.log_temperature for p in g["params"])
    ]
    assert (group["lr"], group["weight_decay"]) == (1e-3, 0.0)


def test_levers_are_off_by_default_and_leave_the_paper_module_as_it_was():
    module = target_only_module()
    assert module.log_temperature is None and not module.augmentation.enabled
    assert all(name.startswith("model.") for name, _ in module.named_parameters())
    groups = module.configure_optimizers()["optimizer"].param_groups
    assert len(groups) == len(module.model.configure_param_groups(0.1))
    assert module.policy().target_return is None  # the horizon T, the paper's


@pytest.mark.parametrize("target", [0.0, -7.0, math.log(N_ACTIONS), 3.0])
def test_an_unreachable_target_entropy_is_refused(target):
    with pytest.raises(ConfigError, match=r"model.target_entropy=.* is out of reach.*log 7"):
        target_only_module(target_entropy=target)


def test_a_learned_temperature_needs_a_positive_starting_lambda():
    with pytest.raises(ConfigError, match="set model.entropy_weight > 0"):
        target_only_module(entropy_weight=0.0, target_entropy=HALF_LOG_7)


def test_augmenting_a_model_without_views_is_refused():
    with pytest.raises(ConfigError, match="model.augmentation.shift moves the views"):
        target_only_module(augmentation=AugmentationConfig(shift=2))


def test_an_exploration_return_reaches_the_dt_policy_and_is_refused_for_markov_modules():
    module = target_only_module(target_return=6.0)
    assert module.policy(1.0).target_return == 6.0
    assert module.policy(1.0, target_return=12.0).target_return == 12.0
    observation = ObservationConfig(rgb=None, depth=None, target=TargetEncoderConfig(8, 8))
    dqn = DQNModule(network=QNetworkConfig(hidden=(8,)), observation=observation)
    OnlineConfig().check_module(dqn)
    with pytest.raises(ConfigError, match="DQNModule does not condition on one"):
        OnlineConfig(target_return=20.0).check_module(dqn)


def test_a_tiny_fit_with_every_lever_on_trains_rolls_out_and_evaluates(
    tiny_dataset, mlflow_root, tiny_args, built, monkeypatch
):
    augmented, rollout_returns = [], []
    augment, rollout = dt_module.augment, online_module.rollout

    def spy_augment(batch, config):
        out = augment(batch, config)
        augmented.append(not torch.equal(out["rgb"], batch["rgb"]))
        return out

    def spy_rollout(policy, *args):
        rollout_returns.append((policy.target_return, policy.temperature))
        return rollout(policy, *args)

    monkeypatch.setattr(dt_module, "augment", spy_augment)
    monkeypatch.setattr(online_module, "rollout", spy_rollout)
    args = [*tiny_args(tiny_dataset, mlflow_root), "--tracking.log_model", "false"]
    args += ["--data.val_episodes", "4", "--data.val_batch_size", "4"]
    args += ["--evaluation.episodes", "4", "--evaluation.offline_stage", "false"]
    args += ["--model.init_args.augmentation.shift", "2"]
    args += ["--model.init_args.augmentation.color_jitter", "0.2"]
    args += ["--model.init_args.target_entropy", str(HALF_LOG_7)]
    args += ["--model.init_args.temperature_learning_rate", "0.01"]
    args += ["--online.target_return", "15"]
    result = fit(args)

    (cli,) = built
    steps = cli.trainer.global_step
    # Training steps only: validation, rollouts and evaluation see the views as rendered.
    assert len(augmented) == steps == 9 and all(augmented)
    assert rollout_returns == [(15.0, 1.0)] * 2  # both online rollouts explore at R_0 = 15
    assert cli.trainer.callback_metrics["train/entropy_temperature"] != pytest.approx(0.1)
    best = load_module(result.best_checkpoint, cli.datamodule.world_hash)
    assert best.augmentation == AugmentationConfig(shift=2, color_jitter=0.2)
    assert best.log_temperature is not None
    assert best.policy().target_return is None  # evaluation keeps the module's return
    assert result.report is not None and result.report.overall.episodes == 4


def test_the_lever_bundle_config_passes_a_fast_dev_run(tiny_dataset, tmp_path, built):
    """configs/experiment/quickstart_levers.yaml as shipped, on the tiny world."""
    args = ["--config", "configs/experiment/quickstart_levers.yaml"]
    args += ["--data.dataset", str(tiny_dataset), "--data.cache_dir", "null"]
    args += ["--data.buffer_size", "64", "--data.val_episodes", "8"]
    args += ["--tracking.root", str(tmp_path / "mlruns"), "--trainer.fast_dev_run", "true"]
    assert fit(args) is None
    (cli,) = built
    module = cli.model
    assert module.augmentation == AugmentationConfig(shift=2, color_jitter=0.2)
    assert module.hparams.target_entropy == pytest.approx(HALF_LOG_7, abs=1e-3)
    assert "train/entropy_temperature" in cli.trainer.callback_metrics
    assert module.online  # the online stage ran its rollout after the one step


def teacher_batch(rtg: float) -> dict[str, torch.Tensor]:
    """Windows whose every step has Q* = (0, 1, ..., 6) and return-to-go ``rtg``."""
    batch = window_batch()
    batch["rtg"] = torch.full_like(batch["rtg"], rtg)
    batch["teacher_q"] = torch.arange(N_ACTIONS, dtype=torch.float32).expand(4, 3, N_ACTIONS)
    return batch


def test_return_following_labels_are_the_teachers_above_the_best_value_and_follow_it_below():
    following = target_only_module(
        teacher_weight=1.0, teacher_temperature=0.1, teacher_conditioning="return"
    )
    plain = target_only_module(teacher_weight=1.0, teacher_temperature=0.1)
    high = teacher_batch(rtg=9.0)
    torch.testing.assert_close(
        following.action_labels(high, N_ACTIONS), plain.action_labels(high, N_ACTIONS)
    )
    assert (plain.action_labels(high, N_ACTIONS).argmax(-1) == 6).all()
    # Asked for 3, the Oracle collects it by action 3; for 2.5, actions 2 and 3 alike.
    assert (following.action_labels(teacher_batch(3.0), N_ACTIONS).argmax(-1) == 3).all()
    halfway = following.action_labels(teacher_batch(2.5), N_ACTIONS)
    torch.testing.assert_close(halfway[:, 2], halfway[:, 3])
    assert (halfway[:, 2] > 0.49).all()


def test_return_following_labels_may_be_the_online_stages_alone():
    module = target_only_module(online_teacher_weight=1.0, teacher_conditioning="return")
    module.online = True
    assert (module.action_labels(teacher_batch(3.0), N_ACTIONS).argmax(-1) == 3).all()


def test_relabelled_windows_ask_for_a_return_in_0_t_and_keep_their_rewards():
    batch = window_batch(n=256)
    batch["mask"][:, 0] = torch.arange(256) % 2 == 0  # every other window left-padded
    batch["rtg"] = torch.where(batch["mask"], batch["rtg"], torch.zeros(()))
    torch.manual_seed(0)
    out = relabel_returns(batch, share=0.5, horizon=10)
    moved = (out["rtg"] != batch["rtg"]).any(dim=1)
    assert 0.35 < moved.float().mean() < 0.65
    first = torch.where(batch["mask"][:, 0], out["rtg"][:, 0], out["rtg"][:, 1])
    assert ((first >= 0) & (first <= 10)).all() and first[moved].std() > 2
    real = batch["mask"][:, 1:] & batch["mask"][:, :-1]
    torch.testing.assert_close(out["rtg"].diff(dim=1)[real], batch["rtg"].diff(dim=1)[real])
    assert (out["rtg"][~batch["mask"]] == 0).all()
    assert relabel_returns(batch, share=0.0, horizon=10) is batch


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"teacher_weight": 1.0, "teacher_conditioning": "value"}, "not one of none, return"),
        ({"teacher_weight": 1.0, "teacher_scope": "online"}, "not one of buffer, rollouts"),
        ({"teacher_conditioning": "return"}, "set model.teacher_weight"),
        (
            {"teacher_weight": 1.0, "teacher_conditioning": "return", "return_relabel": 1.5},
            r"model.return_relabel must lie in \[0, 1\]",
        ),
    ],
)
def test_bad_return_following_settings_are_refused_by_name(kwargs, message):
    with pytest.raises(ConfigError, match=message):
        target_only_module(**kwargs)
