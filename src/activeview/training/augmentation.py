"""Training-time augmentation of a window batch's views (a lever beyond the paper).

Random shift (DrQ, Kostrikov et al. 2020; RAD, Laskin et al. 2020): each view is padded by
``shift`` pixels, replicating its border, and cropped back at a random offset. Colour jitter
scales the RGB view's brightness, contrast and saturation by random factors in
``[1 - s, 1 + s]``. Both draw once per window, so the K steps of a window share one shift and
one colour change (the policy reads the window as one consistent episode), and the shift moves
RGB, depth and the target's boxes together. Draws come from torch's RNG, which
:class:`~activeview.training.policy_module.PolicyModule` seeds per training step.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import torch
from torch import Tensor

from activeview.data.features import cached_name
from activeview.utils.errors import ConfigError

# Index ranges of the two boxes in the target's TARGET_FIELDS: the detector's, the visible one.
BOXES = (slice(0, 4), slice(5, 9))
GREY = (0.299, 0.587, 0.114)  # ITU-R 601 luma, as torchvision's rgb_to_grayscale


@dataclass(frozen=True)
class AugmentationConfig:
    """The ``model.augmentation`` block; every part is off at 0 (the paper trains without).

    Args:
        shift: pixels of the random shift of the views (0 = off; DrQ uses 4 at 84 px).
        color_jitter: strength s of the RGB colour jitter (0 = off, at most 1).
    """

    shift: int = 0
    color_jitter: float = 0.0

    def __post_init__(self) -> None:
        if self.shift < 0:
            raise ValueError(f"model.augmentation.shift must be >= 0 pixels, got {self.shift}")
        if not 0.0 <= self.color_jitter <= 1.0:
            raise ValueError(
                f"model.augmentation.color_jitter must be in [0, 1], got {self.color_jitter}"
            )

    @property
    def enabled(self) -> bool:
        return self.shift > 0 or self.color_jitter > 0

    def check_keys(self, keys: Sequence[str]) -> None:
        """Refuse augmenting cached features (they hold no pixels) or a model without views."""
        if not self.enabled:
            return
        cached = [key for key in keys if cached_name(key) is not None]
        if cached:
            raise ConfigError(
                f"model.augmentation transforms pixels, but the model reads cached features "
                f"({', '.join(cached)}): set model.augmentation.shift 0 and color_jitter 0, "
                "or use a pixel backbone"
            )
        if self.shift and "rgb" not in keys and "depth" not in keys:
            raise ConfigError(
                "model.augmentation.shift moves the views, but observation.rgb and "
                "observation.depth are off: set shift 0 or turn a view on"
            )
        if self.color_jitter and "rgb" not in keys:
            raise ConfigError(
                "model.augmentation.color_jitter changes RGB views, but observation.rgb is off: "
                "set color_jitter 0 or turn observation.rgb on"
            )


def augment(batch: dict[str, Tensor], config: AugmentationConfig) -> dict[str, Tensor]:
    """A copy of the window batch (``rgb`` (B,K,3,H,W) uint8, ``depth`` (B,K,1,H,W),
    ``target`` (B,K,9)) with its views shifted and jittered; other keys are shared."""
    if not config.enabled:
        return batch
    out = dict(batch)
    if config.shift:
        out |= random_shift(batch, config.shift)
    if config.color_jitter and "rgb" in out:
        out["rgb"] = color_jitter(out["rgb"], config.color_jitter)
    return out


def random_shift(batch: dict[str, Tensor], pad: int) -> dict[str, Tensor]:
    """``rgb``, ``depth`` and ``target`` of the batch moved by one offset per window.

    Each window's content moves by (dx, dy) pixels, uniform in [-pad, pad]; the pixels it
    leaves repeat the view's border (replicate padding, then a crop). Boxes are normalised
    pixel edges, so they move by (dx / W, dy / H), clipped to the view; absent (all-zero)
    boxes stay zero.
    """
    views = {key: batch[key] for key in ("rgb", "depth") if key in batch}
    if not views:
        return {}
    first = next(iter(views.values()))
    windows, height, width = first.shape[0], first.shape[-2], first.shape[-1]
    device = first.device
    dx, dy = torch.randint(-pad, pad + 1, (2, windows), device=device)
    # Output pixel (y, x) reads input (y - dy, x - dx), clamped: the replicated border.
    rows = (torch.arange(height, device=device) - dy[:, None]).clamp_(0, height - 1)
    cols = (torch.arange(width, device=device) - dx[:, None]).clamp_(0, width - 1)
    index = torch.arange(windows, device=device)
    out = {}
    for key, view in views.items():
        flat = view.flatten(1, -3)  # (B, K * C, H, W)
        # Advanced indices split by a slice put their dims first: (B, H, W, K * C).
        moved = flat[index[:, None, None], :, rows[:, :, None], cols[:, None, :]]
        out[key] = moved.permute(0, 3, 1, 2).reshape(view.shape).contiguous()
    if "target" in batch:
        out["target"] = shift_boxes(batch["target"], dx / width, dy / height)
    return out


def shift_boxes(target: Tensor, dx: Tensor, dy: Tensor) -> Tensor:
    """``target`` (B,K,9) with both boxes moved by (dx, dy) (B,) in normalised units."""
    offset = torch.stack([dx, dy, dx, dy], dim=1).to(target.dtype)[:, None, :]  # (B, 1, 4)
    out = target.clone()
    for box in BOXES:
        present = target[..., box].ne(0).any(dim=-1, keepdim=True)
        out[..., box] = torch.where(present, (target[..., box] + offset).clamp(0.0, 1.0), 0.0)
    return out


def color_jitter(rgb: Tensor, strength: float) -> Tensor:
    """uint8 views (B,K,3,H,W) with brightness, contrast and saturation scaled by factors
    drawn per window in ``[1 - strength, 1 + strength]``, in that order (torchvision's maths:
    contrast blends with the view's mean grey, saturation with its grey image)."""
    windows = rgb.shape[0]
    factors = 1.0 + strength * (2.0 * torch.rand(3, windows, 1, 1, 1, 1, device=rgb.device) - 1)
    brightness, contrast, saturation = factors
    grey_weights = torch.tensor(GREY, device=rgb.device).view(1, 1, 3, 1, 1)
    image = rgb.float() * brightness
    image.clamp_(0.0, 255.0)
    mean = (image * grey_weights).sum(dim=2, keepdim=True).mean(dim=(-2, -1), keepdim=True)
    image = torch.lerp(mean, image, contrast).clamp_(0.0, 255.0)
    grey = (image * grey_weights).sum(dim=2, keepdim=True)
    image = torch.lerp(grey, image, saturation).clamp_(0.0, 255.0)
    return image.round_().to(torch.uint8)
