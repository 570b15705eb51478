"""The DT LightningModule: the paper's loss, a fast_dev_run of the offline stage, NaN stops."""

from __future__ import annotations

import re

import pytest
import torch
import torch.nn.functional as F

from activeview.algorithms.dt import DecisionTransformerModule, warmup_fraction
from activeview.cli.fit import fit
from activeview.cli.main import main
from activeview.models.decision_transformer import DecisionTransformer, DTConfig
from activeview.models.encoders import TARGET_FEATURES, ObservationConfig, TargetEncoderConfig
from activeview.tracking import find_runs
from activeview.training.checkpoints import load_checkpoint
from activeview.utils.errors import ConfigError


def target_only_module(**kwargs) -> DecisionTransformerModule:
    observation = ObservationConfig(rgb=None, depth=None, target=TargetEncoderConfig(8, 8))
    dt = DTConfig(context=3, horizon=10, n_layer=1, n_head=2, n_embd=16, dropout=0.0)
    return DecisionTransformerModule(dt=dt, observation=observation, **kwargs)


def window_batch(n: int = 4, k: int = 3) -> dict[str, torch.Tensor]:
    generator = torch.Generator().manual_seed(0)
    mask = torch.ones(n, k, dtype=torch.bool)
    mask[0, 0] = False  # a left-padded window
    return {
        "target": torch.rand(n, k, TARGET_FEATURES, generator=generator),
        "target_class": torch.randint(0, 5, (n, k), generator=generator),
        "rtg": torch.rand(n, k, generator=generator) * 10,
        "timestep": torch.arange(k).expand(n, k),
        "action": torch.randint(0, 7, (n, k), generator=generator),
        "mask": mask,
    }


@pytest.mark.parametrize("online", [False, True])
def test_the_loss_is_cross_entropy_minus_lambda_entropy_on_real_steps(online, monkeypatch):
    module = target_only_module(entropy_weight=0.1, online_entropy_weight=0.3)
    module.online = online
    logged = {}
    monkeypatch.setattr(module, "log_dict", lambda metrics, **kwargs: logged.update(metrics))
    batch = window_batch()
    loss = module.training_step(batch, 0)

    with torch.no_grad():
        logits = module.model(batch)[batch["mask"]]
    log_probs = F.log_softmax(logits, dim=-1)
    cross_entropy = F.cross_entropy(logits, batch["action"][batch["mask"]])
    entropy = -(log_probs.exp() * log_probs).sum(-1).mean()
    lam = 0.3 if online else 0.1
    torch.testing.assert_close(loss.detach(), cross_entropy - lam * entropy)
    torch.testing.assert_close(logged["train/entropy"].detach(), entropy)
    assert {"train/loss", "train/cross_entropy", "train/accuracy"} <= set(logged)


@pytest.mark.parametrize("beta", [0.5, 1.0])
def test_teacher_labels_mix_the_buffers_action_with_the_softmax_of_the_oracles_values(
    beta, monkeypatch
):
    module = target_only_module(entropy_weight=0.0, teacher_weight=beta, teacher_temperature=0.5)
    monkeypatch.setattr(module, "log_dict", lambda metrics, **kwargs: None)
    batch = window_batch()
    batch["teacher_q"] = torch.rand(*batch["action"].shape, 7, generator=torch.Generator()) * 3
    loss = module.training_step(batch, 0)

    mask = batch["mask"]
    with torch.no_grad():
        log_probs = F.log_softmax(module.model(batch)[mask], dim=-1)
    labels = (1 - beta) * F.one_hot(batch["action"][mask], 7) + beta * F.softmax(
        batch["teacher_q"][mask] / 0.5, dim=-1
    )
    torch.testing.assert_close(loss.detach(), -(labels * log_probs).sum(-1).mean())


def test_teacher_labels_without_the_teacher_in_the_batch_name_the_data_key():
    module = target_only_module(teacher_weight=1.0)
    with pytest.raises(ConfigError, match="set data.teacher: oracle"):
        module.training_step(window_batch(), 0)


@pytest.mark.parametrize(("online_weight", "online_beta"), [(1.0, 1.0), (None, 0.25)])
def test_the_online_teacher_weight_labels_the_online_stage_only(online_weight, online_beta):
    module = target_only_module(teacher_weight=0.25, online_teacher_weight=online_weight)
    batch = window_batch()
    batch["teacher_q"] = torch.rand(*batch["action"].shape, 7, generator=torch.Generator()) * 3
    mask = batch["mask"]
    behaviour = F.one_hot(batch["action"][mask], 7).float()
    teacher = F.softmax(batch["teacher_q"][mask] / module.hparams.teacher_temperature, dim=-1)
    for online, beta in ((False, 0.25), (True, online_beta)):
        module.online = online
        torch.testing.assert_close(
            module.action_labels(batch, 7), (1 - beta) * behaviour + beta * teacher
        )
    assert module.needs_teacher
    assert not target_only_module(online_teacher_weight=0.0).needs_teacher


def test_a_rollouts_scoped_teacher_labels_the_students_windows_only():
    module = target_only_module(teacher_weight=1.0, teacher_scope="rollouts")
    batch = window_batch()
    batch["teacher_q"] = torch.rand(*batch["action"].shape, 7, generator=torch.Generator()) * 3
    batch["rollout"] = torch.tensor([True, False, True, False])
    mask = batch["mask"]
    labels = module.action_labels(batch, 7)
    behaviour = F.one_hot(batch["action"][mask], 7).float()
    teacher = F.softmax(batch["teacher_q"][mask] / module.hparams.teacher_temperature, dim=-1)
    taught = batch["rollout"][:, None].expand(mask.shape)[mask]
    torch.testing.assert_close(labels[~taught], behaviour[~taught])
    torch.testing.assert_close(labels[taught], teacher[taught])
    assert 0 < taught.sum() < len(taught)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"teacher_weight": 1.5}, "model.teacher_weight"),
        ({"online_teacher_weight": -0.1}, "model.online_teacher_weight"),
        ({"teacher_temperature": 0.0}, "model.teacher_temperature"),
    ],
)
def test_bad_teacher_settings_are_refused_by_name(kwargs, message):
    with pytest.raises(ValueError, match=message):
        target_only_module(**kwargs)


def test_the_learning_rate_warms_up_linearly_then_stays():
    assert [warmup_fraction(step, 4) for step in range(6)] == [0.25, 0.5, 0.75, 1.0, 1.0, 1.0]
    assert warmup_fraction(0, 0) == 1.0


def test_a_fast_dev_run_of_the_offline_stage_trains_one_step_and_records_nothing(
    tiny_dataset, tmp_path, built, tiny_args
):
    root = tmp_path / "mlruns"
    args = [*tiny_args(tiny_dataset, root), "--online", "null", "--trainer.fast_dev_run", "true"]
    assert fit(args) is None
    (cli,) = built
    assert cli.trainer.global_step == 1
    assert not cli.model.online
    assert cli.datamodule.buffer.added == 64  # the offline buffer only
    assert "val/reward_mean" in cli.trainer.callback_metrics  # one validation batch ran
    assert not root.exists()


def test_a_nan_loss_stops_the_run_naming_the_step_and_keeps_the_last_checkpoint(
    tiny_dataset, mlflow_root, monkeypatch, capsys, tiny_args, target_only
):
    forward = DecisionTransformer.forward
    steps = {"trained": 0}

    def nan_from_epoch_1(self, batch, **kwargs):
        logits = forward(self, batch, **kwargs)
        if not self.training:
            return logits  # validation and rollouts run in eval mode
        steps["trained"] += 1
        return logits * float("nan") if steps["trained"] > 3 else logits  # 3 steps per epoch

    monkeypatch.setattr(DecisionTransformer, "forward", nan_from_epoch_1)
    args = [*tiny_args(tiny_dataset, mlflow_root), *target_only, "--online", "null"]
    assert main(["fit", *args]) == 2

    errors = [line for line in capsys.readouterr().err.splitlines() if "error" in line.lower()]
    assert len(errors) == 1, errors
    assert re.match(r"error: the loss is nan at global step 3 \(epoch 1\): lower", errors[0])
    (run,) = find_runs(f"sqlite:///{mlflow_root / 'mlflow.db'}", "tiny", finished_only=False)
    assert run.status == "FAILED"
    last = load_checkpoint(mlflow_root / "checkpoints" / run.run_id / "last.ckpt")
    assert (last["epoch"], last["global_step"]) == (0, 3)  # the epoch before the NaN
    assert all(torch.isfinite(value).all() for value in last["state_dict"].values())


@pytest.mark.parametrize(
    "name", ["dt_offline", "dt_online_expert", "dt_online_random", "quickstart"]
)
def test_every_dt_experiment_config_passes_a_fast_dev_run(name, tiny_dataset, tmp_path, built):
    """The shipped configs as they are, on the tiny world with a smaller buffer and validation."""
    args = ["--config", f"configs/experiment/{name}.yaml", "--data.dataset", str(tiny_dataset)]
    args += ["--data.buffer_size", "64", "--data.val_episodes", "8", "--data.cache_dir", "null"]
    args += ["--tracking.root", str(tmp_path / "mlruns"), "--trainer.fast_dev_run", "true"]
    assert fit(args) is None
    (cli,) = built
    assert cli.trainer.global_step == 1
    assert cli.model.hparams.method == name.replace("_", "-").replace(
        "quickstart", "dt-online-expert"
    )
    assert cli.trainer.gradient_clip_val == 1.0
    if name != "dt_offline":  # the online stage ran its rollout after the one epoch
        assert cli.model.online and cli.datamodule.buffer.added > 64


def test_a_clipped_dt_fit_trains_under_bf16_autocast(tiny_dataset, tmp_path, tiny_args):
    # Lightning refuses gradient clipping (tiny.yaml's 1.0) with an optimizer that unscales
    # gradients itself, as fused ones do.
    args = tiny_args(tiny_dataset, tmp_path / "mlruns")
    args += ["--trainer.precision", "bf16-mixed", "--trainer.fast_dev_run", "true"]
    assert fit(args) is None


def large_gradients(module: DecisionTransformerModule) -> torch.optim.Optimizer:
    optimizer = module.configure_optimizers()["optimizer"]
    for parameter in module.parameters():
        parameter.grad = torch.full_like(parameter, 10.0)
    return optimizer


def gradient_norm(module: DecisionTransformerModule) -> float:
    norms = torch.stack([parameter.grad.norm() for parameter in module.parameters()])
    return float(torch.linalg.vector_norm(norms))


def test_a_fused_optimizer_is_clipped_as_lightning_clips_under_bf16_mixed():
    import lightning as L

    trainer = L.Trainer(
        accelerator="cpu", precision="bf16-mixed", gradient_clip_val=1.0, logger=False
    )
    unfused, fused = target_only_module(), target_only_module(fused_optimizer=True)
    fused.load_state_dict(unfused.state_dict())
    for module in (unfused, fused):
        module.trainer = trainer
    reference, optimizer = large_gradients(unfused), large_gradients(fused)
    assert optimizer.defaults["fused"] and not reference.defaults["fused"]

    unfused.configure_gradient_clipping(reference, 1.0, "norm")
    fused.configure_gradient_clipping(optimizer, 1.0, "norm")
    assert gradient_norm(fused) == pytest.approx(1.0, rel=1e-5)
    for a, b in zip(unfused.parameters(), fused.parameters(), strict=True):
        assert torch.equal(a.grad, b.grad)
    # What the module's own clipping avoids: Lightning's plugin refuses the fused optimizer.
    with pytest.raises(RuntimeError, match="fused"):
        fused.clip_gradients(optimizer, 1.0, "norm")


def test_a_fused_optimizer_clipped_under_a_grad_scaler_is_refused_by_name():
    from types import SimpleNamespace

    module = target_only_module(fused_optimizer=True)
    module.trainer = SimpleNamespace(
        precision_plugin=SimpleNamespace(scaler=object()), precision="16-mixed"
    )
    optimizer = large_gradients(module)
    module.configure_gradient_clipping(optimizer, None, None)  # no clipping: the scaler's job
    with pytest.raises(ConfigError, match=r"model.fused_optimizer: true .*16-mixed"):
        module.configure_gradient_clipping(optimizer, 1.0, "norm")


def test_a_clipped_fit_with_the_fused_optimizer_trains(tiny_dataset, tmp_path, tiny_args, built):
    args = tiny_args(tiny_dataset, tmp_path / "mlruns")
    args += ["--model.init_args.fused_optimizer", "true", "--trainer.fast_dev_run", "true"]
    assert fit(args) is None
    (cli,) = built
    assert cli.trainer.global_step == 1
    assert cli.trainer.optimizers[0].defaults["fused"]
