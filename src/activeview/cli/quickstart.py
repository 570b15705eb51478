"""``activeview quickstart``: the main job on the embedded default world, end to end.

Builds the world if missing, evaluates the reference policies, trains DT-Online-Expert (whose
offline stage is DT-Offline) with ``activeview fit``, evaluates both DTs on the same test
episodes, and writes every report to ``results.json`` with figures beside it.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from activeview.cli.evaluate import episode_strip, write_json
from activeview.data import load_bank
from activeview.data.build import build_dataset
from activeview.data.storage import MANIFEST, DatasetError, read_manifest
from activeview.evaluation.evaluate import evaluate, format_table
from activeview.evaluation.figures import plot_reward_histograms, plot_reward_map
from activeview.evaluation.report import EvaluationReport
from activeview.policies import REFERENCE_POLICIES
from activeview.utils.errors import ConfigError
from activeview.world.config import WorldConfig, load_world_config


def add_arguments(subparsers: argparse._SubParsersAction) -> None:
    qs = subparsers.add_parser(
        "quickstart",
        allow_abbrev=False,
        help="build the quickstart world if missing, "
        "evaluate the reference policies, write the report",
    )
    qs.add_argument("--world", default="configs/world/quickstart.yaml")
    qs.add_argument("--data", type=Path, default=Path("data/quickstart"))
    qs.add_argument("--out", type=Path, default=Path("reports/quickstart"))
    qs.add_argument("--episodes", type=int, default=1000)
    qs.add_argument("--seed", type=int, default=0)
    qs.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    qs.add_argument(
        "--experiment",
        default="configs/experiment/quickstart.yaml",
        help="the DT experiment to train (its dataset is replaced by --data)",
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
    bank = load_bank(args.data, splits=["test"])
    results = {}
    for policy in REFERENCE_POLICIES:
        results[policy] = evaluate(bank, policy, "test", args.episodes, args.seed)
        print(format_table(results[policy]), end="\n\n")
    results |= train_decision_transformers(args)
    write_json(args.out / "results.json", {name: r.to_json() for name, r in results.items()})
    print(format_summary(results))
    episode_strip(bank, "expert", "test", 0, args.seed, args.out / "expert_episode.png")
    plot_reward_map(bank, 0, 0, args.out / "reward_map.png")
    histograms = {name: report.overall.histogram for name, report in results.items()}
    plot_reward_histograms(histograms, args.out / "reward_histograms.png")
    print(f"figures in {args.out}")
    return 0


def train_decision_transformers(args: argparse.Namespace) -> dict[str, EvaluationReport]:
    """DT-Online-Expert trained by ``activeview fit``, and DT-Offline, the model its offline
    stage ended with; both evaluated on the reference policies' test episodes."""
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
        ]
    )
    if run is None or run.report is None or run.offline_report is None:
        raise ConfigError(
            f"{args.experiment} must train an online stage and evaluate it: "
            "give it online: and evaluation: blocks (see configs/experiment/quickstart.yaml)"
        )
    print(f"MLflow run {run.run_id} in {args.tracking_root}")
    return {"dt-offline": run.offline_report.renamed("dt-offline"), "dt-online-expert": run.report}


def format_summary(results: dict[str, EvaluationReport]) -> str:
    """One line per policy: overall reward, failure rate and the ratio to the Expert."""
    expert = results["expert"].overall.reward_mean
    rows = [f"{'policy':<18} {'reward':>13} {'x expert':>8} {'failure':>7}"]
    for name, report in results.items():
        m = report.overall
        reward = f"{m.reward_mean:.2f} ± {m.reward_std:.2f}"
        ratio = m.reward_mean / expert
        rows.append(f"{name:<18} {reward:>13} {ratio:>8.2f} {m.failure_rate:>7.3f}")
    return "\n".join(rows)
