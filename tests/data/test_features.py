"""Cached frozen-encoder features: computed once, verified on load, rebuilt when stale, and read
by training batches, the policies and a fit in place of pixels."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
import torch
import yaml

from activeview.cli.fit import fit
from activeview.cli.main import main
from activeview.data import features as features_module
from activeview.data.features import (
    FEATURE_ENCODERS,
    FEATURE_WIDTH,
    ensure_features,
    feature_paths,
    load_features,
)
from activeview.data.loader import load_bank
from activeview.data.storage import DatasetError
from activeview.envs.batched import BatchedEnv
from activeview.envs.episodes import select_episodes
from activeview.evaluation.rollout import rollout
from activeview.models.decision_transformer import DecisionTransformer, DTConfig
from activeview.models.encoders import ImageEncoderConfig, ObservationConfig
from activeview.models.q_network import QNetwork, QNetworkConfig
from activeview.policies.decision_transformer import DecisionTransformerPolicy
from activeview.policies.markov import MarkovPolicy
from activeview.study.ablation import load_ablation
from activeview.training.collect import collect_trajectories
from activeview.training.windows import gather_batch, gather_transitions

CACHED_KEYS = ("cached:detector", "cached:depth-grid", "target", "target_class")


@pytest.fixture(scope="module")
def dataset(tiny_dataset, tmp_path_factory):
    """A private copy of the tiny dataset with both encoders' features computed."""
    root = tmp_path_factory.mktemp("features") / "dataset"
    shutil.copytree(tiny_dataset, root)
    for name in FEATURE_ENCODERS:
        assert ensure_features(root, name, progress=False)
    return root


@pytest.fixture
def scratch(tiny_dataset, tmp_path):
    root = tmp_path / "dataset"
    shutil.copytree(tiny_dataset, root)
    return root


def encode(name: str, bank, pose: np.ndarray) -> np.ndarray:
    encoder = FEATURE_ENCODERS[name]()
    views = bank.rgb[pose] if encoder.modality == "rgb" else bank.depth[pose]
    return encoder.encode(views).astype(np.float16)


def test_features_are_computed_once_then_reused(dataset, monkeypatch):
    array, record = feature_paths(dataset, "detector")
    stamp = array.stat().st_mtime_ns
    monkeypatch.setattr(features_module, "build_features", pytest.fail)  # no work allowed
    assert not ensure_features(dataset, "detector")
    cache = load_features(dataset, "detector")
    assert array.stat().st_mtime_ns == stamp
    assert cache.features.shape == (cache.offsets[-1], FEATURE_WIDTH["detector"])
    assert json.loads(record.read_text())["shape"] == list(cache.features.shape)


@pytest.mark.parametrize("change", ["world_hash", "encoder_checksum"])
def test_a_stale_cache_is_rebuilt(scratch, change):
    assert ensure_features(scratch, "depth-grid", progress=False)
    _, record_path = feature_paths(scratch, "depth-grid")
    record = json.loads(record_path.read_text())
    record[change] = "0" * 64
    record_path.write_text(json.dumps(record))
    assert ensure_features(scratch, "depth-grid", progress=False)
    assert json.loads(record_path.read_text())[change] != "0" * 64
    assert not ensure_features(scratch, "depth-grid", progress=False)


def test_a_changed_encoder_invalidates_the_cache(scratch, monkeypatch):
    assert ensure_features(scratch, "depth-grid", progress=False)
    monkeypatch.setattr(features_module, "DEPTH_RANGE", 5.0)  # part of the encoder's checksum
    assert ensure_features(scratch, "depth-grid", progress=False)


def test_a_corrupt_cache_is_refused_in_one_line_naming_the_fix(scratch, capsys):
    ensure_features(scratch, "depth-grid", progress=False)
    array, _ = feature_paths(scratch, "depth-grid")
    array.write_bytes(array.read_bytes()[:1000])
    with pytest.raises(DatasetError, match="--force") as error:
        load_features(scratch, "depth-grid")
    assert "\n" not in str(error.value)
    assert main(["dataset", "features", "--dataset", str(scratch), "--encoder", "depth-grid"]) == 2
    assert capsys.readouterr().err.count("\n") == 1
    args = ["dataset", "features", "--dataset", str(scratch), "--encoder", "depth-grid"]
    assert main([*args, "--force", "--no-progress"]) == 0
    assert load_features(scratch, "depth-grid").features.shape[1] == FEATURE_WIDTH["depth-grid"]


def test_a_bank_of_some_plans_holds_the_features_of_its_own_views(dataset):
    bank = load_bank(dataset, splits=["val", "test"], features=list(FEATURE_ENCODERS))
    pose = np.arange(0, bank.n_poses, 7)
    for name in FEATURE_ENCODERS:
        np.testing.assert_allclose(
            bank.features[name][pose], encode(name, bank, pose), rtol=1e-2, atol=1e-2
        )


def test_windows_carry_the_features_of_their_poses(dataset):
    bank = load_bank(dataset, splits=["train"], features=list(FEATURE_ENCODERS))
    trajectories = collect_trajectories(
        bank, "expert", select_episodes(bank, split="train"), 6, 10, 0, None, "tiny"
    )
    traj, start = np.array([0, 3, 5, 5]), np.array([0, 2, 6, 9])
    batch = gather_batch(bank, trajectories, traj, start, 4, CACHED_KEYS, 10.0)
    assert "rgb" not in batch and "depth" not in batch
    mask = batch["mask"].numpy()
    step = batch["timestep"].numpy()
    pose = trajectories.pose[traj[:, None], step][mask]
    for name in FEATURE_ENCODERS:
        values = batch[f"cached:{name}"]
        assert values.dtype == torch.float16
        assert values.shape == (4, 4, FEATURE_WIDTH[name])
        np.testing.assert_allclose(
            values.numpy()[mask], encode(name, bank, pose), rtol=1e-2, atol=1e-2
        )
        assert not values.numpy()[~mask].any()  # padding stays zero
    step = np.array([0, 4, 9, 9])
    transitions = gather_transitions(bank, trajectories, traj, step, CACHED_KEYS, 10.0)
    for key, poses in (
        ("", trajectories.pose[traj, step]),
        ("next_", trajectories.pose[traj, step + 1]),
    ):
        np.testing.assert_array_equal(
            transitions[key + "cached:detector"].numpy(), bank.features["detector"][poses]
        )


def cached_observation() -> ObservationConfig:
    return ObservationConfig(
        rgb=ImageEncoderConfig(backbone="cached:detector", features=16),
        depth=ImageEncoderConfig(backbone="cached:depth-grid", features=16),
    )


def test_policies_look_up_the_features_of_the_poses_they_stand_on(dataset):
    bank = load_bank(dataset, splits=["val"], images=False)  # features read from the dataset
    config = DTConfig(context=3, horizon=10, n_layer=1, n_head=2, n_embd=16, dropout=0.0)
    model = DecisionTransformer(config, cached_observation()).eval()
    assert model.observation.keys == CACHED_KEYS
    seen = []
    encode_step = model.encode
    model.encode = lambda obs: seen.append(obs) or encode_step(obs)
    env = BatchedEnv(bank, horizon=10, images=False)
    records = rollout(DecisionTransformerPolicy(model), env, np.arange(5), seed=0)
    assert len(seen) == 10
    expected = load_features(dataset, "detector").rows(bank.plan_names)
    for t, obs in enumerate(seen):
        np.testing.assert_array_equal(obs["cached:detector"].numpy(), expected[records.pose[:, t]])
    network = QNetwork(QNetworkConfig(horizon=10), cached_observation()).eval()
    markov = rollout(MarkovPolicy(network), env, np.arange(5), seed=0)
    assert markov.pose.shape == records.pose.shape


def test_a_cached_observation_rejects_a_view_of_the_wrong_modality():
    with pytest.raises(ValueError, match="encodes rgb views"):
        ObservationConfig(depth=ImageEncoderConfig(backbone="cached:detector"))
    with pytest.raises(ValueError, match="unknown cached encoder"):
        ImageEncoderConfig(backbone="cached:nothing")


def test_the_end_to_end_observation_still_reads_pixels():
    assert ObservationConfig().keys == ("rgb", "depth", "target", "target_class")


def test_a_fast_dev_run_trains_on_cached_features(dataset, tmp_path, tiny_args, monkeypatch):
    args = [
        *tiny_args(dataset, tmp_path / "mlruns"),
        "--model.init_args.observation.rgb.backbone",
        "cached:detector",
        "--model.init_args.observation.depth.backbone",
        "cached:depth-grid",
        "--trainer.fast_dev_run",
        "true",
    ]
    monkeypatch.setattr(BatchedEnv, "_observe", _no_pixels(BatchedEnv._observe))
    assert fit(args) is None


def test_a_fit_loads_each_cached_encoder_once_per_bank(dataset, tmp_path, tiny_args, monkeypatch):
    loads = []
    original = features_module.load_features

    def counted(root, name, build=True):
        loads.append(name)
        return original(root, name, build)

    monkeypatch.setattr(features_module, "load_features", counted)
    args = [
        *tiny_args(dataset, tmp_path / "mlruns"),
        "--model.init_args.observation.rgb.backbone",
        "cached:detector",
        "--model.init_args.observation.depth.backbone",
        "cached:depth-grid",
    ]
    assert fit(args).report is not None
    # The train+val bank, then the test bank; train-heldout evaluates on the first. Every
    # policy and evaluation reads the features attached to its bank, never the file again.
    assert sorted(loads) == ["depth-grid", "depth-grid", "detector", "detector"]


def _no_pixels(observe):
    def wrapped(self):
        assert not self.images, "a cached-feature policy must not gather views"
        return observe(self)

    return wrapped


ROLLOUTS_ONLY = ["--model.init_args.teacher_scope", "rollouts"]


@pytest.mark.parametrize(
    ("recipe", "levers"),
    [
        ("quickstart_teacher", []),
        ("default_teacher", []),
        ("quickstart_teacher_rtg", []),
        ("quickstart_teacher", ROLLOUTS_ONLY),
        ("default_60_teacher_rtg", []),
        ("default_60_teacher_rtg_8000", []),
    ],
)
def test_the_teacher_recipe_passes_a_fast_dev_run_with_its_online_rollout(
    recipe, levers, dataset, tmp_path
):
    """The teacher recipes as shipped: cached features, the Oracle's labels, DAgger online."""
    args = [
        "--config",
        f"configs/experiment/{recipe}.yaml",
        "--data.dataset",
        str(dataset),
        *levers,
    ]
    args += ["--data.buffer_size", "64", "--data.val_episodes", "8", "--data.cache_dir", "null"]
    args += ["--tracking.root", str(tmp_path / "mlruns"), "--trainer.fast_dev_run", "true"]
    assert fit(args) is None


def flat_yaml(path: str) -> dict:
    """A YAML file's leaves by dotted key."""
    out, stack = {}, [("", yaml.safe_load(Path(path).read_text()))]
    while stack:
        prefix, node = stack.pop()
        for key, value in node.items():
            if isinstance(value, dict):
                stack.append((f"{prefix}{key}.", value))
            else:
                out[f"{prefix}{key}"] = value
    return out


def test_the_best_recipe_is_the_paper_budget_teacher_with_return_following_on_60_plans():
    base = flat_yaml("configs/experiment/default_teacher.yaml")
    best = flat_yaml("configs/experiment/default_60_teacher_rtg.yaml")
    changed = {
        key: best.get(key) for key in base.keys() | best.keys() if base.get(key) != best.get(key)
    }
    assert changed == {
        "model.init_args.teacher_conditioning": "return",
        "model.init_args.return_relabel": 1.0,
        "data.dataset": "data/default_60",
        "tracking.experiment": "default-60-teacher-rtg",
    }


def test_the_quickstart_recipe_is_the_teacher_with_the_return_following_row_of_its_ablation():
    plain = flat_yaml("configs/experiment/quickstart_teacher.yaml")
    rtg = flat_yaml("configs/experiment/quickstart_teacher_rtg.yaml")
    changed = {
        key: rtg.get(key) for key in plain.keys() | rtg.keys() if plain.get(key) != rtg.get(key)
    }
    # The row it was measured as, over 6 seeds on the 6-plan world.
    row = load_ablation("configs/ablation/quickstart_6_rtg.yaml").levers["return-following-6-plans"]
    assert changed == {
        **row.overrides,
        "data.dataset": "data/quickstart_6",
        "tracking.experiment": "quickstart-teacher-rtg",
    }


def test_the_long_recipe_is_the_best_recipe_with_twice_the_online_episodes():
    best = flat_yaml("configs/experiment/default_60_teacher_rtg.yaml")
    long = flat_yaml("configs/experiment/default_60_teacher_rtg_8000.yaml")
    changed = {
        key: long.get(key) for key in best.keys() | long.keys() if best.get(key) != long.get(key)
    }
    # The ablation row it was measured as: default_60_rtg.yaml's overrides of the best recipe.
    row = load_ablation("configs/ablation/default_60_rtg.yaml").levers[
        "return-following-8000-online-episodes"
    ]
    assert changed == {**row.overrides, "tracking.experiment": "default-60-teacher-rtg-8000"}
