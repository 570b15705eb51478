"""Detection data rendered from the world, the built-in weights and the detector CLI."""

import argparse
import json
from pathlib import Path

import numpy as np
import pytest

from activeview.cli import detector as cli
from activeview.detection.checkpoint import BUILTIN_WEIGHTS, load_builtin_detector
from activeview.detection.samples import render_detection_samples
from activeview.detection.training import evaluate_map
from activeview.utils.hashing import file_sha256
from activeview.world.catalog import CATEGORY_TARGETS, OBJECT_CLASSES
from activeview.world.config import load_world_config

CONFIGS = Path(__file__).resolve().parents[2] / "configs" / "world"


@pytest.fixture(scope="module")
def tiny_world():
    return load_world_config(CONFIGS / "tiny.yaml")


def test_rendered_samples_are_valid_and_seeded(tiny_world) -> None:
    samples = render_detection_samples(tiny_world, "val", 30, seed=4, progress=False)
    again = render_detection_samples(tiny_world, "val", 30, seed=4, progress=False)
    assert samples.images.shape == (30, 96, 96, 3) and samples.images.dtype == np.uint8
    np.testing.assert_array_equal(samples.images, again.images)

    present = samples.labels >= 0
    assert present.any()
    allowed = {
        OBJECT_CLASSES.index(name) for c in tiny_world.categories for name in CATEGORY_TARGETS[c]
    }
    assert set(samples.labels[present].tolist()) <= allowed
    boxes = samples.boxes[present]
    assert (boxes >= 0).all() and (boxes <= 1).all()
    assert (boxes[:, 2:] > boxes[:, :2]).all()
    assert not samples.boxes[~present].any()


def test_builtin_weights_match_their_card() -> None:
    card = json.loads(BUILTIN_WEIGHTS.with_suffix(".json").read_text())
    detector = load_builtin_detector()
    assert detector.checksum == card["sha256"] == file_sha256(BUILTIN_WEIGHTS)
    assert detector.class_names == OBJECT_CLASSES
    assert BUILTIN_WEIGHTS.stat().st_size < 5 * 2**20


def test_builtin_detector_finds_objects_on_held_out_plans() -> None:
    world = load_world_config(CONFIGS / "default.yaml")
    samples = render_detection_samples(world, "test", 240, seed=7, progress=False)
    metrics = evaluate_map(load_builtin_detector(), samples)
    assert metrics["map_50"] > 0.55  # 0.71 when the weights shipped


def test_fit_and_evaluate_commands_end_to_end(tmp_path, capsys) -> None:
    parser = argparse.ArgumentParser()
    cli.add_arguments(parser.add_subparsers(dest="command"))
    weights = tmp_path / "tiny.pt"
    world = str(CONFIGS / "tiny.yaml")
    fit = parser.parse_args(
        ["detector", "fit", "--world", world, "--out", str(weights), "--views", "64",
         "--eval-views", "16", "--epochs", "1", "--batch-size", "32"]
    )  # fmt: skip
    assert fit.func(fit) == 0
    card = json.loads(weights.with_suffix(".json").read_text())
    assert card["train_views"] == 64 and set(card["metrics"]) == {"val", "test"}
    assert card["command"].startswith("activeview detector fit --world")

    evaluate = parser.parse_args(
        ["detector", "evaluate", "--world", world, "--weights", str(weights), "--splits", "val",
         "--views", "16"]
    )  # fmt: skip
    assert evaluate.func(evaluate) == 0
    assert '"map_50"' in capsys.readouterr().out
