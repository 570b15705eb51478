"""A compact CenterNet ("Objects as Points", Zhou et al. 2019): one conv net, three dense heads.

Every object is a peak in its class's heatmap at output stride 4; the peak cell also regresses the
box size and the sub-cell offset of the box centre. Decoding is a 3x3 max-pool (the only NMS) and a
top-k over all classes and cells. Input sides must be multiples of 16 (the deepest stride).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import torch
import torch.nn.functional as F
from torch import Tensor, nn

from activeview.detection.interface import Detections
from activeview.world.catalog import OBJECT_CLASSES

OUTPUT_STRIDE = 4
INPUT_MULTIPLE = 16
# TTFNet's elliptical Gaussians: sigma = alpha * box side / 6 per axis, in output cells.
GAUSSIAN_ALPHA = 0.54
MIN_SIGMA = 0.25
HEATMAP_PRIOR = 0.1  # initial foreground probability, so the focal loss starts near balanced


@dataclass(frozen=True)
class CenterNetConfig:
    n_classes: int = len(OBJECT_CLASSES)
    widths: tuple[int, ...] = (16, 32, 64, 128)  # channels at strides 2, 4, 8, 16
    neck_width: int = 48  # channels of the stride-4 map the heads read
    size_weight: float = 1.0  # loss weight of the log box size L1
    offset_weight: float = 1.0


class CenterNetOutput(NamedTuple):
    heatmap: Tensor  # (B, C, H/4, W/4) logits
    log_size: Tensor  # (B, 2, H/4, W/4) log of box (w, h) in output cells
    offset: Tensor  # (B, 2, H/4, W/4) box centre minus its cell's corner, in cells


class CenterNetTargets(NamedTuple):
    heatmap: Tensor  # (B, C, h, w) Gaussian-splatted centres, exactly 1 at each centre cell
    cell: Tensor  # (B, K) int64 flat index of each object's centre cell
    log_size: Tensor  # (B, K, 2)
    offset: Tensor  # (B, K, 2)
    mask: Tensor  # (B, K) bool, False for padding objects


def conv_bn(c_in: int, c_out: int, stride: int = 1) -> nn.Sequential:
    return nn.Sequential(
        nn.Conv2d(c_in, c_out, 3, stride, 1, bias=False),
        nn.BatchNorm2d(c_out),
        nn.ReLU(inplace=True),
    )


class ResidualBlock(nn.Module):
    def __init__(self, width: int) -> None:
        super().__init__()
        self.conv1 = conv_bn(width, width)
        self.conv2 = nn.Sequential(
            nn.Conv2d(width, width, 3, 1, 1, bias=False), nn.BatchNorm2d(width)
        )

    def forward(self, x: Tensor) -> Tensor:
        return F.relu(x + self.conv2(self.conv1(x)))


class CenterNet(nn.Module):
    """Strided residual backbone to stride 16, a top-down FPN neck back to stride 4, three heads."""

    def __init__(self, config: CenterNetConfig) -> None:
        super().__init__()
        widths, neck = config.widths, config.neck_width
        self.config = config
        self.stem = conv_bn(3, widths[0], stride=2)
        self.stages = nn.ModuleList(
            nn.Sequential(conv_bn(c_in, c_out, stride=2), ResidualBlock(c_out))
            for c_in, c_out in zip(widths[:-1], widths[1:], strict=True)
        )
        self.laterals = nn.ModuleList(nn.Conv2d(c, neck, 1) for c in widths[1:])
        self.head = nn.Sequential(conv_bn(neck, neck), conv_bn(neck, neck))
        self.heatmap = nn.Conv2d(neck, config.n_classes, 1)
        self.log_size = nn.Conv2d(neck, 2, 1)
        self.offset = nn.Conv2d(neck, 2, 1)
        nn.init.constant_(self.heatmap.bias, float(np.log(HEATMAP_PRIOR / (1 - HEATMAP_PRIOR))))

    def forward(self, x: Tensor) -> CenterNetOutput:
        """``x (B, 3, H, W)`` float images from ``images_to_tensor``."""
        y = self.neck(x)
        return CenterNetOutput(self.heatmap(y), self.log_size(y), self.offset(y))

    def neck(self, x: Tensor) -> Tensor:
        """The stride-4 map ``(B, neck_width, H/4, W/4)`` that the three heads read."""
        x = self.stem(x)
        features = []
        for stage in self.stages:
            x = stage(x)
            features.append(x)
        y = self.laterals[-1](features[-1])
        for lateral, feature in zip(self.laterals[-2::-1], features[-2::-1], strict=True):
            y = F.interpolate(y, scale_factor=2.0, mode="nearest") + lateral(feature)
        return self.head(y)


def images_to_tensor(images: np.ndarray, device: torch.device | str = "cpu") -> Tensor:
    """``(N, H, W, 3) uint8`` RGB to ``(N, 3, H, W)`` float in ``[0, 1]``.

    No mean subtraction: the stem's bias-free conv is followed by BatchNorm, which removes it.
    """
    x = torch.from_numpy(np.ascontiguousarray(images)).to(device)
    return x.permute(0, 3, 1, 2).float().div_(255.0)


def make_targets(
    boxes: Tensor, labels: Tensor, n_classes: int, output_hw: tuple[int, int]
) -> CenterNetTargets:
    """Training targets of ``boxes (B, K, 4)`` normalised xyxy with ``labels (B, K)`` (-1 = pad)."""
    height, width = output_hw
    scale = boxes.new_tensor([width, height, width, height])
    cells = boxes * scale
    centre = (cells[..., :2] + cells[..., 2:]) / 2
    size = (cells[..., 2:] - cells[..., :2]).clamp(min=1e-3)
    corner = torch.minimum(centre.floor(), centre.new_tensor([width - 1, height - 1]))
    mask = labels >= 0

    # Centred on the integer cell, not the true centre, so each object's peak is exactly 1.
    sigma = (GAUSSIAN_ALPHA * size / 6).clamp(min=MIN_SIGMA)
    xs = torch.arange(width, device=boxes.device, dtype=boxes.dtype)
    ys = torch.arange(height, device=boxes.device, dtype=boxes.dtype)
    gx = torch.exp(-((xs - corner[..., :1]) ** 2) / (2 * sigma[..., :1] ** 2))  # (B, K, w)
    gy = torch.exp(-((ys - corner[..., 1:]) ** 2) / (2 * sigma[..., 1:] ** 2))  # (B, K, h)
    gaussians = gy[..., :, None] * gx[..., None, :] * mask[..., None, None]
    index = labels.clamp(min=0)[..., None, None].expand_as(gaussians)
    heatmap = gaussians.new_zeros(boxes.shape[0], n_classes, height, width)
    heatmap = heatmap.scatter_reduce(1, index, gaussians, reduce="amax")

    cell = (corner[..., 1] * width + corner[..., 0]).long()
    return CenterNetTargets(heatmap, cell, size.log(), centre - corner, mask)


def focal_loss(logits: Tensor, target: Tensor, alpha: float = 2.0, beta: float = 4.0) -> Tensor:
    """CenterNet's penalty-reduced pixel-wise focal loss, normalised by the number of objects."""
    positive = target.eq(1.0)
    prob = logits.sigmoid()
    pos_loss = F.logsigmoid(logits) * (1 - prob) ** alpha
    neg_loss = F.logsigmoid(-logits) * prob**alpha * (1 - target) ** beta
    n_objects = positive.sum().clamp(min=1)
    return -torch.where(positive, pos_loss, neg_loss).sum() / n_objects


def gather_cells(dense: Tensor, cell: Tensor) -> Tensor:
    """Values of ``dense (B, F, h, w)`` at flat cells ``(B, K)``, as ``(B, K, F)``."""
    flat = dense.flatten(2)
    return flat.gather(2, cell[:, None, :].expand(-1, flat.shape[1], -1)).transpose(1, 2)


def centernet_loss(
    output: CenterNetOutput, targets: CenterNetTargets, config: CenterNetConfig
) -> dict[str, Tensor]:
    """Focal heatmap loss plus masked L1 on log size and offset at object centres."""
    mask = targets.mask[..., None].float()
    n_objects = mask.sum().clamp(min=1)
    size_l1 = (gather_cells(output.log_size, targets.cell) - targets.log_size).abs()
    offset_l1 = (gather_cells(output.offset, targets.cell) - targets.offset).abs()
    losses = {
        "heatmap": focal_loss(output.heatmap, targets.heatmap),
        "size": (size_l1 * mask).sum() / (2 * n_objects),
        "offset": (offset_l1 * mask).sum() / (2 * n_objects),
    }
    losses["total"] = (
        losses["heatmap"]
        + config.size_weight * losses["size"]
        + config.offset_weight * losses["offset"]
    )
    return losses


def decode(
    output: CenterNetOutput, max_detections: int, score_threshold: float
) -> tuple[Tensor, Tensor, Tensor]:
    """Peak extraction: ``boxes (B, D, 4)`` normalised xyxy, ``labels (B, D)``, ``scores (B, D)``.

    Sorted by descending score; entries below ``score_threshold`` are padding (label -1, zeros).
    """
    heat = output.heatmap.sigmoid()
    batch, n_classes, height, width = heat.shape
    peaks = heat * (F.max_pool2d(heat, 3, stride=1, padding=1) == heat)
    k = min(max_detections, n_classes * height * width)
    scores, flat = peaks.flatten(1).topk(k)
    labels, cell = flat // (height * width), flat % (height * width)

    centre = torch.stack([cell % width, cell // width], dim=-1) + gather_cells(output.offset, cell)
    half = gather_cells(output.log_size, cell).exp() / 2
    scale = heat.new_tensor([width, height])
    boxes = (torch.cat([centre - half, centre + half], dim=-1) / scale.repeat(2)).clamp(0.0, 1.0)

    keep = scores >= score_threshold
    boxes = boxes * keep[..., None]
    labels = torch.where(keep, labels, -1)
    scores = scores * keep
    if k < max_detections:
        pad = max_detections - k
        boxes, scores = F.pad(boxes, (0, 0, 0, pad)), F.pad(scores, (0, pad))
        labels = F.pad(labels, (0, pad), value=-1)
    return boxes, labels, scores


class CenterNetDetector:
    """A frozen CenterNet behind the ``Detector`` interface: eval mode, no autograd, chunked.

    Keeps the ``max_detections`` best peaks per image and pads those below ``score_threshold``.
    """

    def __init__(
        self,
        model: CenterNet,
        class_names: tuple[str, ...],
        checksum: str,
        max_detections: int = 32,
        score_threshold: float = 0.05,
        device: torch.device | str = "cpu",
        batch_size: int = 64,  # faster than 256 on 2 CPU cores: the activations stay in cache
    ) -> None:
        if len(class_names) != model.config.n_classes:
            raise ValueError(
                f"{len(class_names)} class names for a model of {model.config.n_classes} classes"
            )
        self.model = model.to(device).eval().requires_grad_(False)
        self.class_names = tuple(class_names)
        self.checksum = checksum
        self.device = torch.device(device)
        self.max_detections = max_detections
        self.score_threshold = score_threshold
        self.batch_size = batch_size

    def detect(self, images: np.ndarray) -> Detections:
        check_images(images)
        parts = [Detections.empty(0, self.max_detections)]
        with torch.inference_mode():
            for start in range(0, len(images), self.batch_size):
                x = images_to_tensor(images[start : start + self.batch_size], self.device)
                boxes, labels, scores = decode(
                    self.model(x), self.max_detections, self.score_threshold
                )
                parts.append(
                    Detections(
                        boxes=boxes.cpu().numpy(),
                        labels=labels.cpu().numpy().astype(np.int16),
                        scores=scores.cpu().numpy(),
                    )
                )
        return Detections.concatenate(parts)


def check_images(images: np.ndarray) -> None:
    """Raise a one-line error unless ``images`` is an ``(N, H, W, 3) uint8`` batch it can take."""
    if images.ndim != 4 or images.shape[-1] != 3 or images.dtype != np.uint8:
        raise ValueError(
            f"expected (N, H, W, 3) uint8 RGB images, got {images.dtype} {tuple(images.shape)}"
        )
    height, width = images.shape[1:3]
    if height % INPUT_MULTIPLE or width % INPUT_MULTIPLE:
        raise ValueError(
            f"image size {height}x{width} is not a multiple of {INPUT_MULTIPLE}: resize or crop"
        )
