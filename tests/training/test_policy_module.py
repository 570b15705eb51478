"""PolicyModule's shared training-step logging."""

from __future__ import annotations

from mlflow.tracking import MlflowClient

from activeview.cli.fit import fit
from activeview.training.policy_module import PolicyModule


def _train_loss_history(tiny_args, tiny_dataset, root, target_only, progress_bar: bool):
    args = [*tiny_args(tiny_dataset, root), *target_only, "--tracking.log_model", "false"]
    args += ["--data.val_episodes", "4", "--data.val_batch_size", "4"]
    args += ["--evaluation.episodes", "4", "--evaluation.offline_stage", "false"]
    args += ["--trainer.log_every_n_steps", "2"]
    args += ["--trainer.enable_progress_bar", str(progress_bar).lower()]
    result = fit(args)
    client = MlflowClient(f"sqlite:///{root / 'mlflow.db'}")
    history = client.get_metric_history(result.run_id, "train/loss")
    return [(m.step, m.value) for m in sorted(history, key=lambda m: m.step)]


def test_skipping_unread_steps_leaves_the_mlflow_record_unchanged(
    tiny_args, tiny_dataset, target_only, tmp_path, empty_mlflow_db, monkeypatch
):
    """Without a progress bar only the steps Lightning writes are logged; the record is the
    one every step's logging gives (9 steps, every 2nd written)."""
    logged_steps = []
    log_dict = PolicyModule.log_dict

    def counting_log_dict(self, metrics, **kwargs):
        logged_steps.append("train/loss" in metrics)
        return log_dict(self, metrics, **kwargs)

    monkeypatch.setattr(PolicyModule, "log_dict", counting_log_dict)
    records, counts = [], []
    for progress_bar in (True, False):
        root = tmp_path / f"mlruns-{progress_bar}"
        root.mkdir()
        root.joinpath("mlflow.db").write_bytes(empty_mlflow_db.read_bytes())
        history = _train_loss_history(tiny_args, tiny_dataset, root, target_only, progress_bar)
        records.append(history)
        counts.append(sum(logged_steps))
        logged_steps.clear()
    every_step, skipped = records
    assert [step for step, _ in every_step] == [1, 3, 5, 7]
    assert skipped == every_step
    assert counts == [9, 4]  # a progress bar shows every step's values
