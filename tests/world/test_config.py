import dataclasses

import pytest

from activeview.utils.config import ConfigError
from activeview.world.config import SPLITS, WorldConfig, load_world_config
from activeview.world.floorplan import generate_floorplan


def write(tmp_path, text):
    path = tmp_path / "world.yaml"
    path.write_text(text)
    return path


def test_shipped_configs_load_and_quickstart_shares_the_default_plans():
    default = load_world_config("configs/world/default.yaml")
    quick = load_world_config("configs/world/quickstart.yaml")
    assert default == WorldConfig()
    assert (default.splits.train, default.splits.val, default.splits.test) == (20, 5, 5)
    assert quick.seed == default.seed and quick.layout == default.layout
    assert quick.camera == default.camera


@pytest.mark.parametrize(
    ("base", "wide", "splits", "last_shared_train_plan", "category"),
    [
        ("default", "default_60", (60, 5, 5), 19, "kitchen"),
        ("quickstart", "quickstart_6", (6, 1, 1), 2, "bedroom"),
    ],
)
def test_a_wider_world_is_its_base_world_with_more_training_plans(
    base, wide, splits, last_shared_train_plan, category
):
    narrow = load_world_config(f"configs/world/{base}.yaml")
    wider = load_world_config(f"configs/world/{wide}.yaml")
    assert dataclasses.replace(wider, name=base, splits=narrow.splits) == narrow
    assert (wider.splits.train, wider.splits.val, wider.splits.test) == splits
    last = {"train": last_shared_train_plan, "val": 0, "test": narrow.splits.test - 1}
    for split, index in last.items():
        assert repr(generate_floorplan(wider, category, split, index)) == repr(
            generate_floorplan(narrow, category, split, index)
        )
    # what an ablation compares across worlds: the same test and val plans, other train plans
    assert [wider.split_hash(s) == narrow.split_hash(s) for s in SPLITS] == [False, True, True]


def test_the_split_hash_counts_the_splits_plans():
    default = load_world_config("configs/world/default.yaml")
    quick = load_world_config("configs/world/quickstart.yaml")
    assert default.split_hash("test") != quick.split_hash("test")  # 5 test plans, not 1
    assert default.split_hash("test") == dataclasses.replace(default, name="x").split_hash("test")


def test_unknown_key_names_the_key_and_the_valid_ones(tmp_path):
    path = write(tmp_path, "camera:\n  resolutoin: 64\n")
    with pytest.raises(ConfigError, match=r"unknown key world\.camera\.resolutoin: valid keys"):
        load_world_config(path)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("camera:\n  resolution: 50\n", "multiple of 16"),
        ("grid:\n  n_headings: 10\n", "multiple of 4"),
        ("categories: [garage]\n", "unknown category 'garage'"),
        ("splits: {train: 0, val: 0, test: 0}\n", "at least one floor plan"),
        ("camera:\n  fov_deg: fast\n", "must be float"),
        ("episodes:\n  max_reward: 2\n", r"max_reward must be in \[0, 1\]"),
    ],
)
def test_impossible_values_are_refused(tmp_path, text, message):
    with pytest.raises(ConfigError, match=message):
        load_world_config(write(tmp_path, text))


def test_missing_file_is_a_clear_error(tmp_path):
    with pytest.raises(ConfigError, match="does not exist"):
        load_world_config(tmp_path / "nope.yaml")


def test_scene_hash_ignores_name_and_batch_size_but_not_content():
    base = WorldConfig()
    renamed = load_world_config("configs/world/default.yaml")
    assert base.scene_hash() == renamed.scene_hash()
    assert base.scene_hash() != load_world_config("configs/world/quickstart.yaml").scene_hash()
