"""Training CenterNet on in-memory views and scoring any detector with COCO-style mAP.

The data is an argument (``DetectionSamples``), so the same code trains on renders of the world
(``samples.render_detection_samples``) and on synthetic images in the tests.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
import torch
from torch import Tensor
from torchmetrics.detection import MeanAveragePrecision
from tqdm import tqdm

from activeview.detection.centernet import (
    CenterNet,
    CenterNetConfig,
    centernet_loss,
    images_to_tensor,
    make_targets,
)
from activeview.detection.interface import Detector


@dataclass(frozen=True)
class DetectionSamples:
    """Images with ground-truth boxes, padded to K objects per image."""

    images: np.ndarray  # (N, H, W, 3) uint8 RGB
    boxes: np.ndarray  # (N, K, 4) float32 normalised xyxy in [0, 1], zeros for padding
    labels: np.ndarray  # (N, K) int16 class index, -1 for padding

    def __len__(self) -> int:
        return int(self.images.shape[0])

    def __getitem__(self, index: slice | np.ndarray) -> DetectionSamples:
        return DetectionSamples(self.images[index], self.boxes[index], self.labels[index])


@dataclass(frozen=True)
class TrainConfig:
    """Optimisation and augmentation; the defaults trained the shipped weights."""

    epochs: int = 8
    batch_size: int = 64
    lr: float = 4e-3
    weight_decay: float = 1e-4
    warmup_steps: int = 200
    jitter: float = 0.3  # max relative change of brightness, contrast and saturation
    flip: bool = True
    seed: int = 0


@dataclass
class DetectorFit:
    """The trained model (eval mode), the training wall time and the per-epoch mean losses."""

    model: CenterNet
    seconds: float
    history: list[dict[str, float]] = field(default_factory=list)


def colour_jitter(images: Tensor, strength: float, generator: torch.Generator) -> Tensor:
    """Random per-image brightness, contrast and saturation of ``(B, 3, H, W)`` in ``[0, 1]``."""

    def factor() -> Tensor:
        u = torch.rand(images.shape[0], 1, 1, 1, generator=generator)
        return 1 + strength * (2 * u - 1)

    images = images * factor()
    mean = images.mean(dim=(1, 2, 3), keepdim=True)
    images = (images - mean) * factor() + mean
    gray = images.mean(dim=1, keepdim=True)
    return ((images - gray) * factor() + gray).clamp(0.0, 1.0)


def horizontal_flip(
    images: Tensor, boxes: Tensor, labels: Tensor, generator: torch.Generator
) -> tuple[Tensor, Tensor]:
    """Mirror a random half of the images and their boxes (padding boxes stay all-zero)."""
    flip = torch.rand(images.shape[0], generator=generator) < 0.5
    images = torch.where(flip[:, None, None, None], images.flip(-1), images)
    x0, y0, x1, y1 = boxes.unbind(-1)
    mirrored = torch.stack([1 - x1, y0, 1 - x0, y1], dim=-1)
    return images, torch.where((flip[:, None] & (labels >= 0))[..., None], mirrored, boxes)


def augment(
    images: Tensor, boxes: Tensor, labels: Tensor, config: TrainConfig, generator: torch.Generator
) -> tuple[Tensor, Tensor]:
    """Colour jitter, then an optional horizontal flip, of a training batch."""
    images = colour_jitter(images, config.jitter, generator)
    if config.flip:
        images, boxes = horizontal_flip(images, boxes, labels, generator)
    return images, boxes


def parameter_groups(model: torch.nn.Module, weight_decay: float) -> list[dict]:
    """Decay conv weights only; BatchNorm parameters and biases are left alone."""
    params = [p for p in model.parameters() if p.requires_grad]
    return [
        {"params": [p for p in params if p.ndim >= 2], "weight_decay": weight_decay},
        {"params": [p for p in params if p.ndim < 2], "weight_decay": 0.0},
    ]


def warmup_cosine(step: int, warmup_steps: int, total_steps: int) -> float:
    """Learning-rate multiplier: linear warm-up, then cosine decay to zero."""
    if step < warmup_steps:
        return (step + 1) / warmup_steps
    progress = (step - warmup_steps) / max(1, total_steps - warmup_steps)
    return 0.5 * (1 + math.cos(math.pi * min(1.0, progress)))


def fit_detector(
    train: DetectionSamples,
    model_config: CenterNetConfig,
    config: TrainConfig,
    progress: bool = True,
) -> DetectorFit:
    """Train a CenterNet from scratch on ``train``; returns it in eval mode."""
    if len(train) < config.batch_size:
        raise ValueError(
            f"{len(train)} training views is fewer than one batch of {config.batch_size}"
        )
    torch.manual_seed(config.seed)
    generator = torch.Generator().manual_seed(config.seed)
    model = CenterNet(model_config).train()
    optimizer = torch.optim.AdamW(parameter_groups(model, config.weight_decay), lr=config.lr)
    steps_per_epoch = len(train) // config.batch_size
    total_steps = config.epochs * steps_per_epoch
    schedule = torch.optim.lr_scheduler.LambdaLR(
        optimizer, lambda step: warmup_cosine(step, config.warmup_steps, total_steps)
    )

    start = time.perf_counter()
    result = DetectorFit(model=model, seconds=0.0)
    bar = tqdm(total=total_steps, desc="detector fit", disable=not progress, unit="step")
    for epoch in range(config.epochs):
        order = torch.randperm(len(train), generator=generator).numpy()
        sums: dict[str, float] = {}
        for step in range(steps_per_epoch):
            batch = train[order[step * config.batch_size : (step + 1) * config.batch_size]]
            labels = torch.from_numpy(batch.labels).long()
            images, boxes = augment(
                images_to_tensor(batch.images),
                torch.from_numpy(batch.boxes),
                labels,
                config,
                generator,
            )
            output = model(images)
            targets = make_targets(boxes, labels, model_config.n_classes, output.heatmap.shape[-2:])
            losses = centernet_loss(output, targets, model_config)
            optimizer.zero_grad(set_to_none=True)
            losses["total"].backward()
            optimizer.step()
            schedule.step()
            for name, value in losses.items():
                sums[name] = sums.get(name, 0.0) + value.item()
            bar.update()
            bar.set_postfix(epoch=epoch, loss=f"{losses['total'].item():.3f}")
        result.history.append({name: total / steps_per_epoch for name, total in sums.items()})
    bar.close()
    result.seconds = time.perf_counter() - start
    model.eval()
    return result


def evaluate_map(
    detector: Detector, samples: DetectionSamples, batch_size: int = 512
) -> dict[str, float]:
    """COCO mAP (IoU .50:.95), mAP@50 and mAP@75 overall and AP per class, via torchmetrics.

    Boxes are scaled to pixels first so COCO's small/medium/large areas mean what they say.
    Classes absent from ``samples`` get no per-class entry.
    """
    height, width = samples.images.shape[1:3]
    scale = torch.tensor([width, height, width, height], dtype=torch.float32)
    metric = MeanAveragePrecision(box_format="xyxy", iou_type="bbox", class_metrics=True)
    for start in range(0, len(samples), batch_size):
        chunk = samples[start : start + batch_size]
        detections = detector.detect(chunk.images)
        predictions = [
            {
                "boxes": torch.from_numpy(detections.boxes[i][keep]) * scale,
                "scores": torch.from_numpy(detections.scores[i][keep]),
                "labels": torch.from_numpy(detections.labels[i][keep]).long(),
            }
            for i, keep in enumerate(detections.valid)
        ]
        targets = [
            {
                "boxes": torch.from_numpy(chunk.boxes[i][keep]) * scale,
                "labels": torch.from_numpy(chunk.labels[i][keep]).long(),
            }
            for i, keep in enumerate(chunk.labels >= 0)
        ]
        metric.update(predictions, targets)
    result = metric.compute()
    summary = {key: float(result[key]) for key in ("map", "map_50", "map_75")}
    classes = result["classes"].reshape(-1).tolist()
    per_class = result["map_per_class"].reshape(-1).tolist()
    for label, ap in zip(classes, per_class, strict=True):
        if ap >= 0:  # torchmetrics reports -1 for classes without ground truth
            summary[f"ap/{detector.class_names[label]}"] = ap
    return summary
