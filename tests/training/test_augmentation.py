"""Random shift and colour jitter of window batches: what moves, what stays, per window."""

from __future__ import annotations

import pytest
import torch

from activeview.training.augmentation import AugmentationConfig, augment
from activeview.utils.errors import ConfigError

WINDOWS, STEPS, SIZE, PAD = 16, 3, 12, 3


def marked_batch() -> dict[str, torch.Tensor]:
    """Black views with one bright pixel per step (a different place each step), its box as
    the detector's and the visible box, and a left-padded first window."""
    rgb = torch.zeros(WINDOWS, STEPS, 3, SIZE, SIZE, dtype=torch.uint8)
    depth = torch.zeros(WINDOWS, STEPS, 1, SIZE, SIZE, dtype=torch.float16)
    target = torch.zeros(WINDOWS, STEPS, 9)
    mask = torch.ones(WINDOWS, STEPS, dtype=torch.bool)
    for k in range(STEPS):
        y, x = 4 + k, 5 - k
        rgb[:, k, :, y, x] = 255
        depth[:, k, 0, y, x] = 7.0
        box = torch.tensor([x, y, x + 1, y + 1]) / SIZE
        target[:, k, 0:4] = box
        target[:, k, 4] = 0.6
        target[:, k, 5:9] = box
    target[1, :, 0:5] = 0.0  # window 1: the detector misses the target
    rgb[0, 0], depth[0, 0], target[0, 0], mask[0, 0] = 0, 0, 0, False
    return {"rgb": rgb, "depth": depth, "target": target, "mask": mask}


def bright_pixel(view: torch.Tensor) -> tuple[int, int]:
    (y,), (x,) = torch.nonzero(view, as_tuple=True)
    return int(y), int(x)


def test_a_shift_moves_views_and_boxes_together_by_one_offset_per_window():
    batch = marked_batch()
    torch.manual_seed(0)
    out = augment(batch, AugmentationConfig(shift=PAD))

    assert {key: (v.shape, v.dtype) for key, v in out.items()} == {
        key: (v.shape, v.dtype) for key, v in batch.items()
    }
    offsets = set()
    for b in range(WINDOWS):
        moves = set()
        for k in range(1 if b == 0 else 0, STEPS):  # window 0's first step is padding
            y, x = bright_pixel(batch["rgb"][b, k, 0])
            y2, x2 = bright_pixel(out["rgb"][b, k, 0])
            assert bright_pixel(out["depth"][b, k, 0]) == (y2, x2)
            assert out["rgb"][b, k].count_nonzero() == 3  # the pixel stayed inside the view
            moves.add((y2 - y, x2 - x))
            box = torch.tensor([x2, y2, x2 + 1, y2 + 1]) / SIZE
            torch.testing.assert_close(out["target"][b, k, 5:9], box)
            if b != 1:
                torch.testing.assert_close(out["target"][b, k, 0:4], box)
            assert out["target"][b, k, 4] == batch["target"][b, k, 4]  # the score stays
        (move,) = moves  # every step of the window moved alike
        assert max(map(abs, move)) <= PAD
        offsets.add(move)
    assert len(offsets) > 1  # windows draw their own offsets
    assert not out["target"][1, :, 0:4].any()  # an absent box stays absent
    for key in ("rgb", "depth", "target"):
        assert not out[key][0, 0].any()  # padding stays zero
    assert out["mask"] is batch["mask"]


def test_a_shift_replicates_the_border_and_clips_boxes_to_the_view():
    # Each pixel holds its own coordinates, y * SIZE + x, so the output says where it read.
    grid = torch.arange(SIZE * SIZE, dtype=torch.uint8).view(SIZE, SIZE)
    rgb = grid.expand(WINDOWS, 1, 3, SIZE, SIZE).clone()
    target = torch.zeros(WINDOWS, 1, 9)
    target[:, :, 0:4] = torch.tensor([0.0, 0.0, 1.0, 1.0])  # a box filling the view
    torch.manual_seed(1)
    out = augment({"rgb": rgb, "target": target}, AugmentationConfig(shift=PAD))

    centre = SIZE // 2
    position = torch.arange(SIZE)
    for b in range(WINDOWS):
        read = int(out["rgb"][b, 0, 0, centre, centre])
        dy, dx = centre - read // SIZE, centre - read % SIZE
        rows, cols = (position - dy).clamp(0, SIZE - 1), (position - dx).clamp(0, SIZE - 1)
        expected = (rows[:, None] * SIZE + cols[None, :]).to(torch.uint8)
        assert (out["rgb"][b, 0] == expected).all()
        box = (torch.tensor([dx, dy, SIZE + dx, SIZE + dy]) / SIZE).clamp(0, 1)
        torch.testing.assert_close(out["target"][b, 0, 0:4], box)


def test_colour_jitter_changes_rgb_alike_across_a_window_and_leaves_depth_and_target():
    generator = torch.Generator().manual_seed(0)
    view = torch.randint(0, 256, (1, 1, 3, SIZE, SIZE), dtype=torch.uint8, generator=generator)
    batch = marked_batch()
    batch["rgb"] = view.expand(WINDOWS, STEPS, -1, -1, -1).clone()
    torch.manual_seed(0)
    out = augment(batch, AugmentationConfig(color_jitter=0.4))

    assert out["rgb"].dtype == torch.uint8 and out["rgb"].shape == batch["rgb"].shape
    assert out["depth"] is batch["depth"] and out["target"] is batch["target"]
    assert (out["rgb"] == out["rgb"][:, :1]).all()  # one colour change per window
    changed = (out["rgb"][:, 0].float() - view[0].float()).abs().mean(dim=(1, 2, 3))
    assert (changed > 1).all()
    assert len({tuple(out["rgb"][b, 0, :, 0, 0].tolist()) for b in range(WINDOWS)}) > 1


def test_augmentation_is_reproducible_from_the_torch_seed_and_off_by_default():
    batch = marked_batch()
    config = AugmentationConfig(shift=PAD, color_jitter=0.2)
    torch.manual_seed(5)
    first = augment(batch, config)
    torch.manual_seed(5)
    second = augment(batch, config)
    for key in batch:
        torch.testing.assert_close(first[key], second[key])
    assert augment(batch, AugmentationConfig()) is batch


def test_augmenting_cached_features_or_missing_views_is_refused_naming_the_keys():
    config = AugmentationConfig(shift=4)
    with pytest.raises(ConfigError, match=r"cached features \(cached:detector\)"):
        config.check_keys(["cached:detector", "depth", "target"])
    with pytest.raises(ConfigError, match="observation.rgb and observation.depth are off"):
        config.check_keys(["target", "target_class"])
    with pytest.raises(ConfigError, match="observation.rgb is off"):
        AugmentationConfig(color_jitter=0.2).check_keys(["depth", "target"])
    AugmentationConfig().check_keys(["cached:detector", "cached:depth-grid"])  # off: fine
    with pytest.raises(ValueError, match="shift must be >= 0"):
        AugmentationConfig(shift=-1)
    with pytest.raises(ValueError, match=r"color_jitter must be in \[0, 1\]"):
        AugmentationConfig(color_jitter=1.5)
