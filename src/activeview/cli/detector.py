"""``activeview detector fit`` and ``activeview detector evaluate``.

``add_arguments`` registers both under the main CLI's subparsers. Each command returns an exit
code and raises one-line errors (ConfigError, DetectorWeightsError, ValueError) for main to print.
"""

from __future__ import annotations

import argparse
import json
import shlex
from collections.abc import Sequence
from dataclasses import asdict, replace
from pathlib import Path

import torch

from activeview.detection.centernet import CenterNetConfig, CenterNetDetector
from activeview.detection.checkpoint import BUILTIN_WEIGHTS, detector_from_config, save_detector
from activeview.detection.interface import Detector
from activeview.detection.samples import render_detection_samples
from activeview.detection.training import TrainConfig, evaluate_map, fit_detector
from activeview.world.catalog import OBJECT_CLASSES
from activeview.world.config import WorldConfig, load_world_config

DEFAULT_WORLD = "configs/world/default.yaml"
SPLIT_CHOICES = ("train", "val", "test")
TRAIN = TrainConfig()


def add_arguments(subparsers: argparse._SubParsersAction) -> None:
    """Add ``detector fit`` and ``detector evaluate`` to the main CLI's subcommands."""
    detector = subparsers.add_parser(
        "detector", allow_abbrev=False, help="train or evaluate the frozen detector"
    )
    commands = detector.add_subparsers(dest="detector_command", required=True)

    fit = commands.add_parser(
        "fit", allow_abbrev=False, help="train CenterNet on renders of the training plans"
    )
    fit.add_argument("--world", default=DEFAULT_WORLD, help="world YAML (default: %(default)s)")
    fit.add_argument("--out", type=Path, default=BUILTIN_WEIGHTS, help="weights file to write")
    fit.add_argument("--views", type=int, default=48_000, help="training views")
    fit.add_argument("--eval-views", type=int, default=2_000, help="views per evaluation split")
    fit.add_argument("--epochs", type=int, default=TRAIN.epochs)
    fit.add_argument("--batch-size", type=int, default=TRAIN.batch_size)
    fit.add_argument("--lr", type=float, default=TRAIN.lr)
    fit.add_argument("--seed", type=int, default=TRAIN.seed)
    fit.add_argument("--threads", type=int, default=None, help="torch CPU threads")
    fit.set_defaults(func=detector_fit_command)

    evaluate = commands.add_parser(
        "evaluate", allow_abbrev=False, help="COCO mAP of a detector on held-out plans"
    )
    evaluate.add_argument(
        "--world", default=DEFAULT_WORLD, help="world YAML (default: %(default)s)"
    )
    evaluate.add_argument(
        "--weights", default=None, help="'builtin' or a weights file (default: the world's)"
    )
    evaluate.add_argument("--splits", nargs="+", default=["val", "test"], choices=SPLIT_CHOICES)
    evaluate.add_argument("--views", type=int, default=2_000, help="views per split")
    evaluate.add_argument("--seed", type=int, default=1, help="seed of the evaluated poses")
    evaluate.add_argument("--threads", type=int, default=None, help="torch CPU threads")
    evaluate.set_defaults(func=detector_evaluate_command)


def detector_fit_command(args: argparse.Namespace) -> int:
    """Render training views, train, score val and test plans, write the weights and their card."""
    _set_threads(args.threads)
    world = load_world_config(args.world)
    config = TrainConfig(epochs=args.epochs, batch_size=args.batch_size, lr=args.lr, seed=args.seed)
    train = render_detection_samples(world, "train", args.views, seed=args.seed)
    result = fit_detector(train, CenterNetConfig(), config)
    detector = CenterNetDetector(result.model, OBJECT_CLASSES, checksum="unsaved")
    metrics = _evaluate_splits(detector, world, ("val", "test"), args.eval_views, args.seed + 1)
    card = {
        "command": _command_line(args),
        "world": world.name,
        "train_views": len(train),
        "train_seconds": round(result.seconds, 1),
        "parameters": sum(p.numel() for p in result.model.parameters()),
        "train_config": asdict(config),
        "torch": torch.__version__,
        "history": result.history,
        "metrics": metrics,
    }
    checksum = save_detector(result.model, OBJECT_CLASSES, args.out, card)
    print(
        f"wrote {args.out} (sha256 {checksum[:12]}) after {result.seconds / 60:.1f} min of training"
    )
    return 0


def detector_evaluate_command(args: argparse.Namespace) -> int:
    """Print COCO mAP, mAP@50 and per-class AP of a detector on renders of the given splits."""
    _set_threads(args.threads)
    world = load_world_config(args.world)
    detector_config = world.detector
    if args.weights is not None:
        detector_config = replace(detector_config, weights=args.weights)
    detector = detector_from_config(detector_config)
    metrics = _evaluate_splits(detector, world, args.splits, args.views, args.seed)
    print(json.dumps(metrics, indent=2))
    return 0


def _evaluate_splits(
    detector: Detector, world: WorldConfig, splits: Sequence[str], n_views: int, seed: int
) -> dict[str, dict[str, float]]:
    metrics = {}
    for split in splits:
        samples = render_detection_samples(world, split, n_views, seed=seed)
        metrics[split] = {
            name: round(value, 4) for name, value in evaluate_map(detector, samples).items()
        }
        print(f"{split}: mAP {metrics[split]['map']:.3f}  mAP@50 {metrics[split]['map_50']:.3f}")
    return metrics


def _set_threads(threads: int | None) -> None:
    if threads is not None:
        torch.set_num_threads(threads)


def _command_line(args: argparse.Namespace) -> str:
    options = ("world", "out", "views", "eval_views", "epochs", "batch_size", "lr", "seed")
    flags = " ".join(
        f"--{name.replace('_', '-')} {shlex.quote(str(getattr(args, name)))}" for name in options
    )
    return f"activeview detector fit {flags}"
