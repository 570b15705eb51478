"""``activeview evaluate`` and ``activeview plot``: reference policies on a split, and pictures."""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from activeview.data import load_bank
from activeview.data.bank import SceneBank
from activeview.data.features import cached_name
from activeview.envs import DEFAULT_HORIZON, BatchedEnv, select_episodes
from activeview.envs.episodes import (
    DEFAULT_HELDOUT_FRACTION,
    EVALUATION_SPLITS,
    HELDOUT_SPLIT,
    check_heldout_fraction,
    stored_split,
)
from activeview.evaluation.diagnostics import (
    RTGCurve,
    check_rtg_targets,
    pooled_rtg_steps,
    rtg_curve,
)
from activeview.evaluation.evaluate import evaluate, evaluation_episodes, format_table
from activeview.evaluation.figures import plot_episode, plot_reward_map
from activeview.evaluation.report import EvaluationReport
from activeview.evaluation.rollout import rollout
from activeview.evaluation.statistics import Interval
from activeview.policies import POLICIES, make_policy
from activeview.utils.errors import ConfigError
from activeview.world.catalog import CATEGORIES
from activeview.world.config import SPLITS

logger = logging.getLogger(__name__)


def add_arguments(subparsers: argparse._SubParsersAction) -> None:
    ev = subparsers.add_parser(
        "evaluate", allow_abbrev=False, help="evaluate a policy on a split's episodes"
    )
    ev.add_argument("--dataset", required=True, type=Path)
    ev.add_argument(
        "--policy",
        required=True,
        nargs="+",
        help=f"one of {', '.join(POLICIES)}, or a checkpoint (.ckpt) written by activeview fit; "
        "with --rtg-targets, several checkpoints (one per training seed) also pool their curves",
    )
    ev.add_argument(
        "--split",
        default="test",
        choices=EVALUATION_SPLITS,
        help="test: the unseen floor plans (default); train-heldout: the training plans from "
        "start poses no training trajectory started from (the paper's protocol)",
    )
    ev.add_argument(
        "--heldout-fraction",
        type=float,
        default=None,
        help="share of the training plans' start poses held out (train / train-heldout); "
        f"default: the checkpoint's data.heldout_fraction, else {DEFAULT_HELDOUT_FRACTION}",
    )
    ev.add_argument(
        "--category",
        nargs="+",
        default=None,
        choices=CATEGORIES,
        help="room categories (default: a checkpoint's, else all in the dataset)",
    )
    ev.add_argument("--episodes", type=int, default=1000)
    ev.add_argument("--seed", type=int, default=0)
    ev.add_argument("--horizon", type=int, default=DEFAULT_HORIZON)
    ev.add_argument(
        "--target-return",
        type=float,
        default=None,
        help="first return-to-go of a return-conditioned checkpoint (the Decision "
        "Transformer); default: the one it was trained with (model.target_return, else T)",
    )
    ev.add_argument(
        "--rtg-targets",
        type=float,
        nargs="+",
        default=None,
        metavar="R",
        help="instead of the report, the RTG curve of a return-conditioned checkpoint: its "
        "greedy reward at each target return on the same episodes, with each step's paired "
        "95 %% interval (e.g. 2 4 6 8 10)",
    )
    ev.add_argument(
        "--json", type=Path, default=None, help="write the report (or the RTG curve) here"
    )
    ev.set_defaults(func=evaluate_command)

    plot = subparsers.add_parser(
        "plot", allow_abbrev=False, help="draw an episode strip or a reward map (PNG)"
    )
    kinds = plot.add_subparsers(dest="plot_command", required=True)
    episode = kinds.add_parser(
        "episode", allow_abbrev=False, help="RGB/depth views along one episode"
    )
    episode.add_argument("--dataset", required=True, type=Path)
    episode.add_argument("--policy", default="expert")
    episode.add_argument("--split", default="test", choices=SPLITS)
    episode.add_argument("--episode", type=int, default=0, help="index into the split's episodes")
    episode.add_argument("--seed", type=int, default=0)
    episode.add_argument("--out", required=True, type=Path)
    episode.set_defaults(func=plot_episode_command)
    reward_map = kinds.add_parser(
        "reward-map", allow_abbrev=False, help="reward of one object over a floor plan"
    )
    reward_map.add_argument("--dataset", required=True, type=Path)
    reward_map.add_argument("--plan", required=True, help="e.g. bathroom/test-000")
    reward_map.add_argument("--slot", type=int, default=0, help="target object slot")
    reward_map.add_argument("--out", required=True, type=Path)
    reward_map.set_defaults(func=plot_reward_map_command)


def evaluate_command(args: argparse.Namespace) -> int:
    if args.heldout_fraction is not None:
        check_heldout_fraction(args.heldout_fraction, "--heldout-fraction")
    if args.rtg_targets is not None:
        return rtg_curve_command(args)
    if len(args.policy) > 1:
        raise ConfigError(
            f"--policy takes one policy, got {len(args.policy)}: only --rtg-targets pools the "
            "curves of several checkpoints"
        )
    args = with_policy(args, args.policy[0])
    if is_checkpoint(args.policy):
        report = checkpoint_report(args)
    else:
        if args.target_return is not None:
            raise ConfigError(
                f"--target-return conditions a trained Decision Transformer, not the "
                f"{args.policy} policy: give a checkpoint or drop it"
            )
        make_policy(args.policy)  # an unknown name fails before the dataset is read
        split = stored_split(args.split)
        bank = load_bank(args.dataset, args.category, splits=[split], images=False)
        fraction = args.heldout_fraction
        report = evaluate(
            bank,
            args.policy,
            args.split,
            args.episodes,
            args.seed,
            args.horizon,
            DEFAULT_HELDOUT_FRACTION if fraction is None else fraction,
        )
    print(format_table(report))
    if args.json is not None:
        write_json(args.json, report.to_json())
    return 0


def is_checkpoint(policy: str) -> bool:
    """Whether ``--policy`` names a trained checkpoint rather than a reference policy."""
    return policy not in POLICIES and (policy.endswith(".ckpt") or Path(policy).is_file())


def with_policy(args: argparse.Namespace, policy: str) -> argparse.Namespace:
    """A copy of ``args`` naming the one ``policy``."""
    return argparse.Namespace(**(vars(args) | {"policy": policy}))


def rtg_curve_command(args: argparse.Namespace) -> int:
    """``--rtg-targets``: each checkpoint's RTG curve on the episodes its report would use;
    with several checkpoints, their steps pooled as well."""
    if args.target_return is not None:
        raise ConfigError(
            "--target-return and --rtg-targets both set the return-to-go: give one of them"
        )
    for policy in args.policy:
        if not is_checkpoint(policy):
            raise ConfigError(
                f"--rtg-targets rolls out a trained Decision Transformer, not the {policy} "
                "policy: give a checkpoint or drop it"
            )
    check_rtg_targets(args.rtg_targets, "--rtg-targets")
    curves, records = [], []
    for policy in args.policy:
        curve, transfer = checkpoint_rtg_curve(with_policy(args, policy))
        title = f"RTG curve of {policy}, split {args.split}, horizon {args.horizon}"
        if transfer:
            title += f", transfer test from world {transfer['checkpoint_world']['world_hash']}"
        print(title)
        print(curve.format())
        curves.append(curve)
        records.append({"policy": policy, "transfer": transfer} | curve.to_json())
    context = {"split": args.split, "seed": args.seed}
    if len(curves) == 1:
        content = records[0] | context
    else:
        steps, rise = pooled_rtg_steps(curves)
        print(format_pooled_steps(curves[0].targets, steps, rise, len(curves)))
        pooled = {"steps": [dataclasses.asdict(s) for s in steps], "rise": dataclasses.asdict(rise)}
        content = context | {"curves": records, "pooled": pooled}
    if args.json is not None:
        write_json(args.json, content)
    return 0


def format_pooled_steps(
    targets: np.ndarray, steps: list[Interval], rise: Interval, checkpoints: int
) -> str:
    """The pooled steps of several checkpoints' curves, one line each, then the rise."""
    rows = [f"pooled over {checkpoints} checkpoints (bootstrap over checkpoints, then episodes):"]
    for low, high, step in zip(targets[:-1], targets[1:], steps, strict=True):
        rows.append(f"  {low:g} -> {high:g}: {step.text(signed=True)}")
    rows.append(f"  rise {targets[0]:g} -> {targets[-1]:g}: {rise.text(signed=True)}")
    return "\n".join(rows)


def checkpoint_rtg_curve(args: argparse.Namespace) -> tuple[RTGCurve, dict[str, Any] | None]:
    """The greedy RTG curve of the Decision Transformer in ``args.policy`` at
    ``args.rtg_targets``, on the episodes ``activeview evaluate`` draws for the same split,
    number and seed, and the transfer record (None on the checkpoint's own world)."""
    import torch

    module, bank, fraction, transfer = load_checkpoint(args)
    if not module.conditions_on_return:
        raise ConfigError(
            f"--rtg-targets conditions a Decision Transformer; {args.policy} holds "
            f"{module.hparams.method}, which reads no return-to-go: drop --rtg-targets"
        )
    pool = select_episodes(bank, split=args.split, heldout_fraction=fraction)
    ids, _ = evaluation_episodes(pool, args.episodes, args.seed)
    env = BatchedEnv(bank, horizon=args.horizon, max_depth=module.max_depth, images=module.images)
    with torch.no_grad():
        policy_for = partial(module.policy, 0.0)  # greedy, at each target return
        curve = rtg_curve(policy_for, env, ids, args.rtg_targets, args.seed, len(ids))
    return curve, transfer


def checkpoint_report(args: argparse.Namespace) -> EvaluationReport:
    """The report of the policy in checkpoint ``args.policy`` on its trained categories,
    refused for a world whose observations differ; on a compatible world other than its own,
    the report records the transfer."""
    from activeview.training.policy_module import evaluate_module

    module, bank, fraction, transfer = load_checkpoint(args)
    if args.target_return is not None:
        if not module.conditions_on_return:
            raise ConfigError(
                f"--target-return conditions a Decision Transformer; {args.policy} holds "
                f"{module.hparams.method}, which reads no return-to-go: drop --target-return"
            )
        module.hparams.target_return = args.target_return
    report = evaluate_module(
        module,
        bank,
        module.hparams.method,
        args.split,
        args.episodes,
        args.seed,
        args.horizon,
        fraction,
    )
    return dataclasses.replace(report, transfer=transfer)


def load_checkpoint(
    args: argparse.Namespace,
) -> tuple[Any, SceneBank, float, dict[str, Any] | None]:
    """The module of checkpoint ``args.policy`` (refused for a world whose observations
    differ), the bank of ``args.split`` on its trained categories with the views it reads, the
    held-out share of the training starts, and the transfer record (None on its own world)."""
    # Lightning and torch load only for learned policies: they take seconds to import.
    from activeview.training.checkpoints import (
        World,
        checkpoint_meta,
        load_module,
        transfer_record,
    )

    world = World.of(args.dataset)
    meta = checkpoint_meta(args.policy)
    module = load_module(args.policy, world)
    fraction = args.heldout_fraction
    if fraction is None:
        fraction = meta.get("heldout_fraction", DEFAULT_HELDOUT_FRACTION)
        if "heldout_fraction" not in meta and args.split == HELDOUT_SPLIT:
            logger.warning(
                "%s predates held-out training starts: it may have trained from the %s starts",
                args.policy,
                HELDOUT_SPLIT,
            )
    categories = args.category or meta.get("categories")
    features = [name for key in module.observation_keys if (name := cached_name(key))]
    bank = load_bank(
        args.dataset,
        categories,
        splits=[stored_split(args.split)],
        images=module.images,
        features=features,
        view_sizes=module.view_sizes,
    )
    return module, bank, fraction, transfer_record(meta, world)


def write_json(path: Path, content: dict) -> None:
    """Write ``content`` atomically; a failed write leaves neither ``path`` nor a partial file."""
    path.parent.mkdir(parents=True, exist_ok=True)
    partial = path.with_name(path.name + ".partial")
    try:
        partial.write_text(json.dumps(content, indent=2) + "\n")
        partial.replace(path)
    except OSError:
        partial.unlink(missing_ok=True)
        raise
    print(f"wrote {path}")


def episode_strip(
    dataset_or_bank, policy: str, split: str, episode: int, seed: int, out: Path
) -> Path:
    bank = (
        dataset_or_bank
        if not isinstance(dataset_or_bank, Path)
        else load_bank(dataset_or_bank, splits=[split])
    )
    pool = select_episodes(bank, split=split)
    if not 0 <= episode < len(pool):
        raise ConfigError(f"--episode {episode} is out of range: {split} has {len(pool)} episodes")
    env = BatchedEnv(bank, horizon=DEFAULT_HORIZON, images=False)
    records = rollout(make_policy(policy), env, pool[[episode]], np.random.SeedSequence(seed))
    return plot_episode(bank, records, 0, out)


def plot_episode_command(args: argparse.Namespace) -> int:
    path = episode_strip(args.dataset, args.policy, args.split, args.episode, args.seed, args.out)
    print(f"wrote {path}")
    return 0


def plot_reward_map_command(args: argparse.Namespace) -> int:
    category, rest = args.plan.split("/") if "/" in args.plan else (args.plan, "")
    split = rest.rsplit("-", 1)[0]
    if category not in CATEGORIES or split not in SPLITS:
        raise ConfigError(
            f"--plan {args.plan!r}: expected <category>/<split>-<index>, e.g. bathroom/test-000"
        )
    bank = load_bank(args.dataset, categories=[category], splits=[split], images=False)
    if args.plan not in bank.plan_names:
        raise ConfigError(
            f"--plan {args.plan!r} is not in {args.dataset}: it has {', '.join(bank.plan_names)}"
        )
    plan = bank.plan_names.index(args.plan)
    targets = int((bank.object_class[plan] >= 0).sum())
    if not 0 <= args.slot < targets:
        raise ConfigError(
            f"--slot {args.slot} is out of range: {args.plan} has target slots 0..{targets - 1}"
        )
    print(f"wrote {plot_reward_map(bank, plan, args.slot, args.out)}")
    return 0
