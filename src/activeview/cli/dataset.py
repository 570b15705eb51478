"""``activeview dataset build | verify | info | features | export-minari``."""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

from activeview.data.build import build_dataset
from activeview.data.features import (
    FEATURE_ENCODERS,
    ensure_features,
    feature_paths,
    load_features,
)
from activeview.data.inspect import dataset_info, verify_dataset
from activeview.envs.batched import DEFAULT_HORIZON
from activeview.policies import POLICIES
from activeview.world.config import load_world_config


def parse_shard(text: str) -> tuple[int, int]:
    try:
        index, count = (int(part) for part in text.split("/"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"--shard {text!r}: expected I/N, e.g. 0/4") from None
    if not 0 <= index < count:
        raise argparse.ArgumentTypeError(f"--shard {text!r}: I must be in [0, N)")
    return index, count


def add_arguments(subparsers: argparse._SubParsersAction) -> None:
    dataset = subparsers.add_parser(
        "dataset", allow_abbrev=False, help="build, verify or describe a dataset"
    )
    commands = dataset.add_subparsers(dest="dataset_command", required=True)

    build = commands.add_parser(
        "build", allow_abbrev=False, help="render and reward every pose of a world"
    )
    build.add_argument("--world", required=True, help="world YAML, e.g. configs/world/default.yaml")
    build.add_argument("--out", required=True, type=Path, help="dataset directory")
    build.add_argument(
        "--workers",
        type=int,
        default=os.cpu_count() or 1,
        help="parallel worker processes (default: one per core)",
    )
    build.add_argument(
        "--shard",
        type=parse_shard,
        default=(0, 1),
        help="build only shard I of N (I/N), e.g. one per machine",
    )
    build.add_argument("--no-progress", action="store_true", help="no progress bar")
    build.set_defaults(func=build_command)

    verify = commands.add_parser("verify", allow_abbrev=False, help="check a dataset's integrity")
    verify.add_argument("path", type=Path)
    verify.add_argument(
        "--deep",
        action="store_true",
        help="also re-derive poses, moves, objects, rewards and episodes and compare",
    )
    verify.set_defaults(func=verify_command)

    info = commands.add_parser("info", allow_abbrev=False, help="counts per category and split")
    info.add_argument("path", type=Path)
    info.add_argument("--json", action="store_true", help="print JSON")
    info.set_defaults(func=info_command)

    features = commands.add_parser(
        "features",
        allow_abbrev=False,
        help="compute a frozen encoder's features of every view (the cached training path)",
    )
    features.add_argument("--dataset", required=True, type=Path, help="dataset directory")
    features.add_argument("--encoder", choices=sorted(FEATURE_ENCODERS), default="detector")
    features.add_argument(
        "--force", action="store_true", help="recompute even when the cache is up to date"
    )
    features.add_argument("--no-progress", action="store_true", help="no progress bar")
    features.set_defaults(func=features_command)

    export = commands.add_parser(
        "export-minari",
        help="write a behaviour policy's episodes on the training plans as a Minari dataset",
    )
    export.add_argument("--dataset", required=True, type=Path, help="dataset directory")
    export.add_argument("--policy", choices=sorted(POLICIES), default="expert")
    export.add_argument("--episodes", type=int, default=1000, help="episodes to write")
    export.add_argument("--seed", type=int, default=0)
    export.add_argument("--horizon", type=int, default=DEFAULT_HORIZON, help="steps per episode")
    export.add_argument("--category", default=None, help="one room category (default: all)")
    export.add_argument(
        "--no-images", action="store_true", help="observe the target only (no rgb, depth)"
    )
    export.add_argument(
        "--dataset-id",
        default=None,
        help="Minari id (default: activeview/<dataset directory>-<policy>-v0)",
    )
    export.add_argument(
        "--out",
        type=Path,
        default=None,
        help="Minari root directory (default: $MINARI_DATASETS_PATH, else ~/.minari/datasets)",
    )
    export.set_defaults(func=export_minari_command)


def build_command(args: argparse.Namespace) -> int:
    config = load_world_config(args.world)
    manifest = build_dataset(
        config, args.out, workers=args.workers, shard=args.shard, progress=not args.no_progress
    )
    done, missing = len(manifest["plans"]), len(manifest["missing"])
    state = "complete" if manifest["complete"] else f"{missing} plans left to other shards"
    print(f"{args.out}: {done} floor plans built, {state}")
    return 0


def verify_command(args: argparse.Namespace) -> int:
    problems = verify_dataset(args.path, deep=args.deep)
    for problem in problems:
        print(problem)
    print(f"{args.path}: {'OK' if not problems else f'{len(problems)} problems'}")
    return 0 if not problems else 1


def info_command(args: argparse.Namespace) -> int:
    info = dataset_info(args.path)
    if args.json:
        print(json.dumps(info, indent=2))
        return 0
    print(
        f"{info['path']}: world {info['world']} at {info['resolution']} px, "
        f"{'complete' if info['complete'] else 'incomplete'}"
    )
    print(
        f"{'category':<12} {'split':<6} {'plans':>5} {'poses':>7} {'targets':>7} "
        f"{'episodes':>8} {'MB':>7}"
    )
    for category, splits in info["categories"].items():
        for split, row in splits.items():
            print(
                f"{category:<12} {split:<6} {row['plans']:>5} {row['poses']:>7} "
                f"{row['targets']:>7} {row['episodes']:>8} {row['bytes'] / 1e6:>7.1f}"
            )
    return 0


def features_command(args: argparse.Namespace) -> int:
    built = ensure_features(args.dataset, args.encoder, args.force, not args.no_progress)
    cache = load_features(args.dataset, args.encoder, build=False)
    array, _ = feature_paths(args.dataset, args.encoder)
    state = "computed" if built else "up to date"
    print(
        f"{array}: {args.encoder} features {state}, {cache.features.shape[0]} views x "
        f"{cache.features.shape[1]}, {array.stat().st_size / 1e6:.1f} MB"
    )
    return 0


def export_minari_command(args: argparse.Namespace) -> int:
    from activeview.training.export import export_minari  # Minari loads only for exports

    written = export_minari(
        args.dataset,
        args.out,
        args.policy,
        args.episodes,
        args.seed,
        dataset_id=args.dataset_id,
        category=args.category,
        horizon=args.horizon,
        images=not args.no_images,
    )
    print(
        f"{written.path}: Minari dataset {written.dataset_id}, {written.episodes} {args.policy} "
        f"episodes, {written.steps} steps, mean return {written.mean_return:.3f}"
    )
    return 0
