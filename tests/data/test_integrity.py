"""Corruption never passes silently: flipped bits and bytes in each array kind of a plan file."""

import json
import shutil

import h5py
import numpy as np
import pytest

from activeview.cli.main import main
from activeview.data import DatasetError, load_bank
from activeview.data.build import build_dataset
from activeview.data.inspect import verify_dataset
from activeview.data.storage import plan_path
from activeview.world.catalog import OBJECT_CLASSES
from activeview.world.config import load_world_config

PLAN = "bathroom/test-000"


@pytest.fixture
def dataset(tiny_dataset, tmp_path):
    """A private copy of the tiny dataset (the session fixture stays untouched)."""
    return shutil.copytree(tiny_dataset, tmp_path / "dataset")


def flip_bit(path, name: str, index: tuple, bit: int) -> None:
    """Rewrite dataset ``name`` with one bit of one value flipped (HDF5 recompresses it)."""
    with h5py.File(path, "r+") as f:
        values = f[name][()]
        raw = values.view(np.dtype(f"u{values.dtype.itemsize}"))
        raw[index] ^= raw.dtype.type(1 << bit)
        f[name][...] = values


def set_value(path, name: str, index: tuple, value) -> None:
    with h5py.File(path, "r+") as f:
        values = f[name][()]
        values[index] = value
        f[name][...] = values


def first_nonzero(path, name: str) -> tuple:
    with h5py.File(path, "r") as f:
        return tuple(int(i) for i in np.argwhere(f[name][()] != 0)[0])


def assert_refused(dataset, array: str) -> None:
    with pytest.raises(DatasetError) as error:
        load_bank(dataset, splits=["test"], images=False)
    message = str(error.value)
    assert "\n" not in message
    assert str(plan_path(dataset, PLAN)) in message and array in message
    assert "dataset verify --deep" in message


@pytest.mark.parametrize(
    ("array", "index", "bit"),
    [
        ("object_label", (0,), 14),  # far outside the classes
        ("object_label", (0,), 0),  # another valid class: disagrees with the object's kind
        ("pose_heading", (5,), 6),
        ("pose_cell", (3, 0), 9),
        ("next_pose", (10, 0), 20),  # a transition to a pose that does not exist
        ("episode_pose", (0,), 20),
        ("episode_slot", (0,), 8),
        ("det_labels", (0, 0), 9),
        ("det_scores", (0, 0), 30),  # the exponent: a score far above 1
        ("reward", "nonzero", 30),
        ("gt_box", "nonzero", 31),  # the sign: a negative coordinate
        ("det_boxes", (0, 0, 2), 30),
        ("target_box", "nonzero", 30),
        ("visible_pixels", "nonzero", 24),
        ("visible_fraction", "nonzero", 30),
        ("matched_detections", (0, 0), 10),
        ("class_detections", (0, 0), 14),
    ],
)
def test_a_flipped_bit_in_any_index_box_or_score_is_refused_in_one_line(
    dataset, array, index, bit
):
    path = plan_path(dataset, PLAN)
    if index == "nonzero":
        index = first_nonzero(path, array)
    flip_bit(path, array, index, bit)
    assert_refused(dataset, array)


def test_inverted_boxes_and_foreign_classes_are_refused(dataset):
    path = plan_path(dataset, PLAN)
    (pose, slot) = first_nonzero(path, "gt_box")[:2]
    with h5py.File(path, "r") as f:
        box = f["gt_box"][pose, slot]
        kinds = f["object_kind"][()]
    set_value(path, "gt_box", (pose, slot), box[[2, 1, 0, 3]])
    assert_refused(dataset, "gt_box")
    set_value(path, "gt_box", (pose, slot), box)
    # A kitchen object in a bathroom, with its kind rewritten to match.
    set_value(path, "object_kind", 0, b"fridge")
    set_value(path, "object_label", 0, OBJECT_CLASSES.index("fridge"))
    assert kinds[0] != b"fridge"
    assert_refused(dataset, "not a bathroom target")


def test_a_clean_dataset_passes_the_deep_verify(tiny_dataset):
    assert verify_dataset(tiny_dataset, deep=True) == []


def test_deep_verify_finds_in_range_changes_that_only_rederiving_shows(dataset):
    path = plan_path(dataset, PLAN)
    set_value(path, "reward", first_nonzero(path, "reward"), 0.123)
    set_value(path, "next_pose", (0, 0), 1)
    with h5py.File(path, "r") as f:
        n_slots = f["reward"].shape[1]
        slot = f["episode_slot"][0]
    set_value(path, "episode_slot", 0, (slot + 1) % n_slots)
    load_bank(dataset, splits=["test"], images=False)  # every value is in range
    shallow = verify_dataset(dataset)
    assert len(shallow) == 1 and f"{PLAN}: checksum of {path} does not match" in shallow[0]
    deep = verify_dataset(dataset, deep=True)
    assert deep[0] == shallow[0]
    assert all(p.startswith(f"{PLAN}: ") and "\n" not in p for p in deep)
    for expected in (
        "next_pose differs from what the world config give in 1 of",
        "reward differs from what the stored detections and ground-truth boxes give in 1 of",
        "episode_slot differs from what the paper's episode rules give",
    ):
        assert any(expected in problem for problem in deep), expected


def chunk_byte_flip(path, name: str) -> None:
    """Flip one byte inside the first gzip chunk of ``name`` on disk: zlib's check fails."""
    with h5py.File(path, "r") as f:
        info = f[name].id.get_chunk_info(0)
    with open(path, "r+b") as raw:
        raw.seek(info.byte_offset + info.size // 2)
        byte = raw.read(1)
        raw.seek(-1, 1)
        raw.write(bytes([byte[0] ^ 0xFF]))


@pytest.mark.parametrize("array", ["rgb", "depth", "reward", "det_scores"])
def test_a_flipped_byte_in_compressed_data_is_a_one_line_error(dataset, array):
    chunk_byte_flip(plan_path(dataset, PLAN), array)
    with pytest.raises(DatasetError, match="corrupt or truncated.*dataset build") as error:
        load_bank(dataset, splits=["test"], images=True)
    assert "\n" not in str(error.value) and PLAN in str(error.value)
    assert any("checksum" in p for p in verify_dataset(dataset))


def test_a_resumed_build_refuses_a_plan_whose_sha256_changed(dataset):
    path = plan_path(dataset, PLAN)
    flip_bit(path, "object_label", (0,), 0)
    manifest = json.loads((dataset / "manifest.json").read_text())
    with pytest.raises(DatasetError, match="does not match the sha256") as error:
        build_dataset(load_world_config("configs/world/tiny.yaml"), dataset, progress=False)
    assert str(path) in str(error.value) and "delete it" in str(error.value)
    assert json.loads((dataset / "manifest.json").read_text()) == manifest


def test_info_on_a_truncated_plan_is_one_line(dataset, capsys):
    path = plan_path(dataset, PLAN)
    path.write_bytes(path.read_bytes()[:5000])
    assert main(["dataset", "info", str(dataset)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"{path} is corrupt or truncated" in err
    assert main(["dataset", "verify", "--deep", str(dataset)]) == 1
    assert "unreadable" in capsys.readouterr().out
