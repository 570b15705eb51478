"""``activeview reproduce``: the paper's tables and figures from one preset, via MLflow."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

# The submitit launcher's keys (the preset's `slurm`; activeview.study.launchers.SlurmConfig).
SLURM_OPTIONS = (
    ("executor", str, "slurm (sbatch) or local (processes here, to try a preset)"),
    ("partition", str, "the SLURM partition"),
    ("time_min", int, "each job's time limit, minutes"),
    ("cpus_per_task", int, "CPU cores (and torch threads) of each job"),
    ("gpus_per_task", int, "GPUs of each job"),
    ("mem_gb", int, "memory of each job"),
    ("array_parallelism", int, "jobs of the array running at once"),
    ("log_folder", str, "submitit's job files and logs (default <out>/submitit)"),
)


def add_arguments(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "reproduce",
        allow_abbrev=False,
        help="run a preset's methods x categories x seeds and ablation as MLflow runs (skipping "
        "finished ones), then write Table I, Table II and Figure 3 (Markdown, CSV, PNG)",
    )
    parser.add_argument(
        "--preset", required=True, help="smoke, paper (configs/reproduce/) or a preset .yaml"
    )
    parser.add_argument(
        "--out", required=True, type=Path, help="folder of the tables, e.g. reports/smoke"
    )
    parser.add_argument("--dataset", type=Path, default=None, help="replaces the preset's dataset")
    parser.add_argument(
        "--tracking-root", type=Path, default=None, help="replaces the preset's tracking_root"
    )
    parser.add_argument("--workers", type=int, default=None, help="replaces the preset's workers")
    parser.add_argument(
        "--categories",
        type=name_list,
        default=None,
        help="replaces the preset's categories, e.g. kitchen or kitchen,bedroom (a part of a "
        "study now, the rest later: finished runs are reused)",
    )
    parser.add_argument(
        "--seeds", type=seed_list, default=None, help="replaces the preset's seeds, e.g. 0,1,2"
    )
    parser.add_argument(
        "--launcher",
        choices=("local", "submitit"),
        default=None,
        help="local: fits as subprocesses here (default); submitit: one SLURM job array",
    )
    parser.add_argument(
        "--gpus",
        type=device_list,
        default=None,
        help="local workers' GPUs round-robin, e.g. 0,1 (default: every visible GPU if several)",
    )
    for key, kind, text in SLURM_OPTIONS:
        parser.add_argument(
            f"--slurm-{key.replace('_', '-')}",
            dest=f"slurm_{key}",
            type=kind,
            default=None,
            help=f"replaces the preset's slurm.{key}: {text}",
        )
    parser.add_argument(
        "--dry-run", action="store_true", help="list the runs that would run, and stop"
    )
    parser.set_defaults(func=reproduce_command)


def device_list(text: str) -> list[int]:
    try:
        return [int(part) for part in text.split(",")]
    except ValueError:
        message = f"{text!r} is not a list of GPU indices like 0,1"
        raise argparse.ArgumentTypeError(message) from None


def name_list(text: str) -> list[str]:
    return [part.strip() for part in text.split(",") if part.strip()]


def seed_list(text: str) -> list[int]:
    try:
        return [int(part) for part in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a list of seeds like 0,1,2") from None


def reproduce_command(args: argparse.Namespace) -> int:
    # torch, Lightning and MLflow load only for this command: they take seconds to import.
    from activeview.study.presets import load_preset
    from activeview.study.reproduce import reproduce

    changes = {
        "dataset": args.dataset,
        "tracking_root": args.tracking_root,
        "workers": args.workers,
        "categories": args.categories,
        "seeds": args.seeds,
        "launcher": args.launcher,
        "gpus": args.gpus,
        "slurm": {key: getattr(args, f"slurm_{key}") for key, _, _ in SLURM_OPTIONS},
    }
    preset = load_preset(args.preset, changes)
    summary = reproduce(preset, args.out, dry_run=args.dry_run)
    if summary is None:
        return 0
    print(f"wrote {len(summary.written)} files under {args.out} ({args.out / 'tables.md'}: all)")
    missing = summary.missing
    if not missing:
        return 0
    print(
        f"error: {len(missing)} of {summary.planned} runs are missing from the tables:",
        file=sys.stderr,
    )
    for result in missing:
        print(f"  {result.label}: {result.reason}", file=sys.stderr)
    return 1
