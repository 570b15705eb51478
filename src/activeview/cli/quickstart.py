"""``activeview quickstart``: the main job on the embedded default world, end to end."""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from activeview.cli.evaluate import episode_strip, write_json
from activeview.data import load_bank
from activeview.data.build import build_dataset
from activeview.data.storage import MANIFEST, DatasetError, read_manifest
from activeview.evaluation.evaluate import evaluate, format_table
from activeview.evaluation.figures import plot_reward_map
from activeview.world.config import WorldConfig, load_world_config

REFERENCE_POLICIES = ("random", "expert", "oracle")


def add_arguments(subparsers: argparse._SubParsersAction) -> None:
    qs = subparsers.add_parser(
        "quickstart",
        help="build the quickstart world if missing, "
        "evaluate the reference policies, write the report",
    )
    qs.add_argument("--world", default="configs/world/quickstart.yaml")
    qs.add_argument("--data", type=Path, default=Path("data/quickstart"))
    qs.add_argument("--out", type=Path, default=Path("reports/quickstart"))
    qs.add_argument("--episodes", type=int, default=1000)
    qs.add_argument("--seed", type=int, default=0)
    qs.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    qs.set_defaults(func=quickstart_command)


def _is_built(data: Path, config: WorldConfig) -> bool:
    """Whether ``data`` holds the finished dataset of ``config`` (another world is an error)."""
    if not (data / MANIFEST).is_file():
        return False
    manifest = read_manifest(data)
    if manifest["world_hash"] != config.scene_hash():
        raise DatasetError(
            f"{data} holds a dataset of another world config than {config.name}: "
            "delete it or pass --data with a fresh directory"
        )
    return manifest["complete"]


def quickstart_command(args: argparse.Namespace) -> int:
    config = load_world_config(args.world)
    if not _is_built(args.data, config):
        print(f"building the {config.name} world into {args.data}")
        build_dataset(config, args.data, workers=args.workers)
    bank = load_bank(args.data, splits=["test"])
    results = {}
    for policy in REFERENCE_POLICIES:
        results[policy] = evaluate(bank, policy, "test", args.episodes, args.seed)
        print(format_table(results[policy]), end="\n\n")
    write_json(args.out / "results.json", results)
    episode_strip(bank, "expert", "test", 0, args.seed, args.out / "expert_episode.png")
    plot_reward_map(bank, 0, 0, args.out / "reward_map.png")
    print(f"figures in {args.out}")
    return 0
