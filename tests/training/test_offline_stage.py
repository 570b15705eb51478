"""An online fit begins with its offline counterpart's fit: ``offline_best.ckpt`` and its
evaluation (``evaluation.offline_best``) are what that fit would give, to the bit. A preset's
``offline_from_online`` relies on it to read the offline methods' rows from the online fits."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import pytest
import torch
import yaml

from activeview.cli.fit import fit
from activeview.training.online import OFFLINE_BEST_CHECKPOINT

EXPERIMENTS = Path("configs/experiment")
OBSERVATION = {"rgb": None, "depth": None, "target": {"hidden": 16, "features": 16}}
NETWORK = {
    "dt": {"dt": {"n_layer": 1, "n_embd": 32}, "warmup_steps": 2},
    "markov": {"network": {"embed_dim": 32, "hidden": [32]}},
}
OFFLINE_EPOCHS = 3  # validated after each, so the best may be any of them
PAIRS = [
    ("dt_offline", "dt_online_expert", "dt"),
    ("cql_dqn_offline", "cql_dqn_online", "markov"),
    ("cql_sac_offline", "cql_sac_online", "markov"),
]


def tiny_args(name: str, family: str, dataset: Path, root: Path, tmp_path: Path) -> list[str]:
    online = "online" in name
    overrides = {
        "model": {"init_args": {"observation": OBSERVATION, **NETWORK[family]}},
        "data": {
            "buffer_size": 16,
            "batch_size": 4,
            "steps_per_epoch": 2,
            "val_episodes": 4,
            "val_batch_size": 4,
            "cache_dir": None,
        },
        "trainer": {
            "max_epochs": OFFLINE_EPOCHS + 1 if online else OFFLINE_EPOCHS,
            "check_val_every_n_epoch": 1,
            "accelerator": "cpu",
            "devices": 1,
            "enable_progress_bar": False,
            "enable_model_summary": False,
        },
        "evaluation": {"episodes": 6, "heldout": False, "offline_best": online},
    }
    if online:
        overrides["online"] = {
            "start_epoch": OFFLINE_EPOCHS,
            "episodes_per_rollout": 4,
            "max_episodes": 4,
        }
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(overrides))
    config = ["--config", str(EXPERIMENTS / f"{name}.yaml"), "--config", str(path)]
    return [*config, "--data.dataset", str(dataset), "--tracking.root", str(root)]


@pytest.mark.parametrize(("offline", "online", "family"), PAIRS)
def test_the_offline_stage_of_an_online_fit_is_the_offline_fit(
    offline, online, family, tiny_dataset, mlflow_root, tmp_path
):
    own = fit(tiny_args(offline, family, tiny_dataset, mlflow_root, tmp_path))
    stage = fit(tiny_args(online, family, tiny_dataset, mlflow_root, tmp_path))
    checkpoints = mlflow_root / "checkpoints"
    expected = torch.load(checkpoints / own.run_id / own.report.checkpoint, weights_only=False)
    copied = torch.load(checkpoints / stage.run_id / OFFLINE_BEST_CHECKPOINT, weights_only=False)
    assert copied["epoch"] == expected["epoch"] < OFFLINE_EPOCHS
    assert expected["state_dict"].keys() == copied["state_dict"].keys()
    for key, value in expected["state_dict"].items():
        assert torch.equal(value, copied["state_dict"][key]), key
    report = stage.reports["test_offline_best"]
    assert report.policy == f"{online.replace('_', '-')}@offline_best"
    assert report.checkpoint == OFFLINE_BEST_CHECKPOINT
    # The same report but for its names: every metric and episode reward.
    assert replace(report, policy=own.report.policy, checkpoint=own.report.checkpoint) == own.report
    assert "test_offline" in stage.reports  # the model that left the stage, as before
