"""Loading a bank with its views resized once to the image encoders' input size."""

from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as F

from activeview.data.loader import load_bank, resize_views
from activeview.models.encoders import ImageEncoder, ImageEncoderConfig


def test_views_are_stored_at_the_requested_sizes_as_the_encoders_would_resize_them(
    tiny_dataset,
):
    full = load_bank(tiny_dataset, splits=["val"])
    small = load_bank(tiny_dataset, splits=["val"], view_sizes={"rgb": 16, "depth": 24})
    assert small.rgb.shape == (full.n_poses, 16, 16, 3) and small.rgb.dtype == np.uint8
    assert small.depth.shape == (full.n_poses, 24, 24) and small.depth.dtype == np.float16
    np.testing.assert_array_equal(small.reward, full.reward)
    # The encoders' own resize in float32; stored RGB is rounded to uint8, half a level at most.
    pixels = torch.from_numpy(full.rgb).permute(0, 3, 1, 2).float()
    expected = F.interpolate(pixels, size=(16, 16), mode="bilinear", antialias=True)
    stored = torch.from_numpy(small.rgb).permute(0, 3, 1, 2).float()
    assert (stored - expected).abs().max() <= 0.5 + 1e-4
    np.testing.assert_array_equal(small.depth, resize_views(full.depth, 24))
    unchanged = load_bank(tiny_dataset, splits=["val"], view_sizes={"rgb": full.rgb.shape[1]})
    np.testing.assert_array_equal(unchanged.rgb, full.rgb)
    np.testing.assert_array_equal(unchanged.depth, full.depth)


def test_an_encoder_reads_stored_small_views_as_it_reads_large_ones(tiny_dataset):
    torch.manual_seed(0)
    encoder = ImageEncoder(ImageEncoderConfig(channels=(8, 16), image_size=16), 3, (255.0,) * 3)
    full = load_bank(tiny_dataset, splits=["val"])
    small = load_bank(tiny_dataset, splits=["val"], view_sizes={"rgb": 16})
    with torch.no_grad():
        from_full = encoder(torch.from_numpy(full.rgb[:8]).permute(0, 3, 1, 2))
        from_small = encoder(torch.from_numpy(small.rgb[:8]).permute(0, 3, 1, 2))
    # Rounding to uint8 moves a pixel by half a level at most: features barely move.
    torch.testing.assert_close(from_small, from_full, atol=0.05, rtol=0.0)
