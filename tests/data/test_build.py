import dataclasses
import json

import h5py
import numpy as np
import pytest

from activeview.data import DatasetError, load_bank
from activeview.data.build import build_dataset
from activeview.data.inspect import dataset_info, verify_dataset
from activeview.data.storage import plan_path


@pytest.fixture(scope="module")
def built(micro_config, tmp_path_factory):
    out = tmp_path_factory.mktemp("micro")
    manifest = build_dataset(micro_config, out, workers=2, progress=False)
    return out, manifest


def test_build_writes_every_plan_and_a_complete_manifest(built, micro_config):
    out, manifest = built
    assert manifest["complete"] and not manifest["missing"]
    assert sorted(manifest["plans"]) == ["bathroom/test-000", "bathroom/train-000"]
    assert manifest["world_hash"] == micro_config.scene_hash()
    assert verify_dataset(out) == []


def test_loaded_bank_is_consistent(built):
    out, _ = built
    bank = load_bank(out)
    n, res = bank.n_poses, 96
    assert bank.rgb.shape == (n, res, res, 3) and bank.depth.shape == (n, res, res)
    assert bank.next_pose.min() >= 0 and bank.next_pose.max() < n
    for plan in range(bank.n_plans):
        poses = bank.plan_poses(plan)
        assert (bank.pose_plan[poses] == plan).all()
        assert (bank.next_pose[poses] >= poses.start).all()
        assert (bank.next_pose[poses] < poses.stop).all()
    assert len(bank.episodes) > 0
    assert (bank.object_class[bank.episode_plan(), bank.episodes.slot] >= 0).all()
    light = load_bank(out, splits=["test"], images=False)
    assert light.rgb is None and light.plan_names == ("bathroom/test-000",)


def test_rerun_skips_finished_plans_and_resumes_missing_ones(built, micro_config, tmp_path):
    out, _ = built
    first = plan_path(out, "bathroom/train-000")
    before = first.stat().st_mtime_ns
    assert build_dataset(micro_config, out, workers=1, progress=False)["complete"]
    assert first.stat().st_mtime_ns == before

    shard = tmp_path / "sharded"
    part = build_dataset(micro_config, shard, workers=1, shard=(1, 2), progress=False)
    assert not part["complete"] and part["missing"] == ["bathroom/train-000"]
    with pytest.raises(DatasetError, match="incomplete.*rerun `activeview dataset build"):
        load_bank(shard)
    (shard / "plans" / "bathroom" / "train-000.h5.partial").write_bytes(b"half a file")
    assert build_dataset(micro_config, shard, workers=1, shard=(0, 2), progress=False)["complete"]
    assert not list(shard.rglob("*.partial"))


def test_a_different_world_or_detector_is_refused_on_resume(built, micro_config):
    out, _ = built
    other = dataclasses.replace(micro_config, seed=1)
    with pytest.raises(DatasetError, match="different world config.*fresh --out"):
        build_dataset(other, out, workers=1, progress=False)


def test_a_different_detector_is_refused_on_resume(built, micro_config, tmp_path):
    import torch

    from activeview.detection.centernet import CenterNet, CenterNetConfig
    from activeview.detection.checkpoint import save_detector
    from activeview.world.catalog import OBJECT_CLASSES

    out, _ = built
    torch.manual_seed(1)
    weights = tmp_path / "other.pt"
    save_detector(CenterNet(CenterNetConfig()), OBJECT_CLASSES, weights, {"note": "other"})
    other = dataclasses.replace(
        micro_config, detector=dataclasses.replace(micro_config.detector, weights=str(weights))
    )
    with pytest.raises(DatasetError, match="different detector weights"):
        build_dataset(other, out, workers=1, progress=False)


def test_info_counts_per_category_and_split(built):
    out, manifest = built
    info = dataset_info(out)
    rows = info["categories"]["bathroom"]
    assert set(rows) == {"train", "test"}
    assert rows["train"]["plans"] == 1 and rows["train"]["episodes"] > 0
    assert json.loads(json.dumps(info)) == info


def test_verify_names_corrupt_files_and_loading_them_fails_clearly(built, tmp_path):
    import shutil

    out, _ = built
    copy = tmp_path / "copy"
    shutil.copytree(out, copy)
    path = plan_path(copy, "bathroom/test-000")
    with h5py.File(path, "r+") as f:
        f["reward"][0, 0] = np.float32(0.123)
    problems = verify_dataset(copy)
    assert len(problems) == 1 and "bathroom/test-000: checksum" in problems[0]
    path.write_bytes(path.read_bytes()[:1000])
    with pytest.raises(DatasetError, match="corrupt or truncated.*dataset build"):
        load_bank(copy, splits=["test"])


def test_missing_dataset_unknown_category_and_bad_schema(built, tmp_path):
    out, _ = built
    with pytest.raises(DatasetError, match="does not exist: build it with `activeview dataset"):
        load_bank(tmp_path / "nowhere")
    with pytest.raises(DatasetError, match="unknown category 'kitchen'.*has bathroom"):
        load_bank(out, categories=["kitchen"])
    with pytest.raises(DatasetError, match="unknown category 'garage'"):
        load_bank(out, categories=["garage"])
    with pytest.raises(DatasetError, match="unknown split 'dev'"):
        load_bank(out, splits=["dev"])
    bad = tmp_path / "bad"
    bad.mkdir()
    manifest = json.loads((out / "manifest.json").read_text())
    (bad / "manifest.json").write_text(json.dumps({**manifest, "schema_version": 99}))
    with pytest.raises(DatasetError, match="schema version 99.*rebuild"):
        load_bank(bad)
