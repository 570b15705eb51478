"""``activeview quickstart``: the main job on the embedded default world, end to end.

Builds the world if missing, evaluates the reference policies, trains DT-Online-Expert (whose
offline stage is DT-Offline) with ``activeview fit`` (by default ``quickstart_teacher_rtg.yaml``:
beyond the paper, the Oracle as a teacher whose labels follow the return-to-go, on cached
features computed on first use),
evaluates every policy on the same episodes under both protocols (``test``: the unseen floor
plans, the headline; ``train-heldout``: the paper's, the training plans from start poses
training never started from), and writes every report to ``results.json`` (``{protocol:
{policy: report}}``) with figures beside it.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

import numpy as np

from activeview.cli.evaluate import episode_strip, write_json
from activeview.data import load_bank
from activeview.data.build import build_dataset
from activeview.data.storage import MANIFEST, DatasetError, read_manifest
from activeview.envs.episodes import HELDOUT_SPLIT
from activeview.evaluation.evaluate import evaluate, format_table
from activeview.evaluation.figures import plot_reward_histograms, plot_reward_map
from activeview.evaluation.metrics import Metrics
from activeview.evaluation.report import EvaluationReport
from activeview.evaluation.statistics import ratio_to_reference
from activeview.policies import REFERENCE_POLICIES
from activeview.utils.errors import ConfigError
from activeview.world.config import WorldConfig, load_world_config

PROTOCOLS = {
    "test": "the unseen test floor plans",
    HELDOUT_SPLIT: "the paper's: the training floor plans, from held-out start poses",
}


def add_arguments(subparsers: argparse._SubParsersAction) -> None:
    qs = subparsers.add_parser(
        "quickstart",
        allow_abbrev=False,
        help="build the quickstart world if missing, "
        "evaluate the reference policies, write the report",
    )
    qs.add_argument("--world", default="configs/world/quickstart_6.yaml")
    qs.add_argument("--data", type=Path, default=Path("data/quickstart_6"))
    qs.add_argument("--out", type=Path, default=Path("reports/quickstart"))
    qs.add_argument("--episodes", type=int, default=1000)
    qs.add_argument("--seed", type=int, default=0)
    qs.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    qs.add_argument(
        "--experiment",
        default="configs/experiment/quickstart_teacher_rtg.yaml",
        help="the DT experiment to train (its dataset is replaced by --data); the default is "
        "beyond the paper (the Oracle teacher with return-following labels on cached "
        "features), quickstart.yaml the end-to-end recipe",
    )
    qs.add_argument("--tracking-root", default="mlruns", help="local MLflow store directory")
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
    args.out.mkdir(parents=True, exist_ok=True)  # a file in the way fails before any work
    if not _is_built(args.data, config):
        print(f"building the {config.name} world into {args.data}")
        build_dataset(config, args.data, workers=args.workers)
    trained = train_decision_transformers(args)
    # The reference policies hold out the training starts the DTs held out.
    fraction = trained[HELDOUT_SPLIT]["dt-online-expert"].heldout_fraction
    bank = load_bank(args.data, splits=["test", "train"], images=False)
    results: dict[str, dict[str, EvaluationReport]] = {}
    for protocol in PROTOCOLS:
        references = {
            policy: evaluate(
                bank, policy, protocol, args.episodes, args.seed, heldout_fraction=fraction
            )
            for policy in REFERENCE_POLICIES
        }
        for report in references.values():
            print(format_table(report), end="\n\n")
        results[protocol] = references | trained[protocol]
    content = {
        protocol: {name: r.to_json() for name, r in reports.items()}
        for protocol, reports in results.items()
    }
    write_json(args.out / "results.json", content)
    for protocol, reports in results.items():
        print(format_summary(protocol, reports), end="\n\n")
    views = load_bank(args.data, splits=["test"])
    episode_strip(views, "expert", "test", 0, args.seed, args.out / "expert_episode.png")
    plot_reward_map(views, 0, 0, args.out / "reward_map.png")
    for protocol, reports in results.items():
        histograms = {name: report.overall.histogram for name, report in reports.items()}
        suffix = "" if protocol == "test" else f"_{protocol.replace('-', '_')}"
        plot_reward_histograms(histograms, args.out / f"reward_histograms{suffix}.png")
    print(f"figures in {args.out}")
    return 0


def train_decision_transformers(
    args: argparse.Namespace,
) -> dict[str, dict[str, EvaluationReport]]:
    """DT-Online-Expert trained by ``activeview fit``, and DT-Offline, the model its offline
    stage ended with; both evaluated under each protocol, on the reference policies'
    episodes: ``{protocol: {policy: report}}``."""
    from activeview.cli.fit import fit  # Lightning and MLflow load only when training

    run = fit(
        [
            "--config",
            args.experiment,
            "--data.dataset",
            str(args.data),
            "--tracking.root",
            args.tracking_root,
            "--evaluation.episodes",
            str(args.episodes),
            "--evaluation.seed",
            str(args.seed),
            "--evaluation.offline_stage",
            "true",
            "--evaluation.split",
            "test",
            "--evaluation.heldout",
            "true",
        ]
    )
    keys = {protocol: protocol.replace("-", "_") for protocol in PROTOCOLS}
    if run is None or any(
        stage not in run.reports for key in keys.values() for stage in (key, f"{key}_offline")
    ):
        raise ConfigError(
            f"{args.experiment} must train an online stage and evaluate it: "
            "give it online: and evaluation: blocks (see configs/experiment/quickstart.yaml)"
        )
    print(f"MLflow run {run.run_id} in {args.tracking_root}")
    return {
        protocol: {
            "dt-offline": run.reports[f"{key}_offline"].renamed("dt-offline"),
            "dt-online-expert": run.reports[key],
        }
        for protocol, key in keys.items()
    }


def format_summary(protocol: str, results: dict[str, EvaluationReport]) -> str:
    """The protocol, then one line per policy: overall reward, its ratio to the Expert with a
    95 % bootstrap interval over the episodes, the same interval paired on the shared episodes,
    and the failure rate."""
    expert = results["expert"]
    rows = [
        f"protocol {protocol} ({PROTOCOLS[protocol]})",
        f"{'policy':<18} {'reward':>13} {'x expert [95 % CI]':>20} {'paired [95 % CI]':>18} "
        f"{'failure':>7}",
    ]
    for name, report in results.items():
        m = report.overall
        reward = f"{m.reward_mean:.2f} ± {m.reward_std:.2f}"
        same = report.episode_key() == expert.episode_key()
        rows.append(
            f"{name:<18} {reward:>13} {expert_ratio_text(m, expert.overall):>20} "
            f"{expert_ratio_text(m, expert.overall, paired=True) if same else 'n/a':>18} "
            f"{m.failure_rate:>7.3f}"
        )
    return "\n".join(rows)


def expert_ratio_text(metrics: Metrics, expert: Metrics, paired: bool = False) -> str:
    """``1.13 [1.06, 1.21]``: mean reward over the Expert's, episodes resampled (2000 times);
    ``paired``: the two drawn together, for policies evaluated on the same episodes."""
    if metrics is expert or metrics.episode_rewards is None or expert.episode_rewards is None:
        return f"{metrics.reward_mean / expert.reward_mean:.2f}"
    return ratio_to_reference(
        np.asarray([metrics.episode_rewards]), np.asarray([expert.episode_rewards]), paired=paired
    ).text()
