"""``activeview ablation``: the lever ablation of an ablation file, as MLflow runs and a table."""

from __future__ import annotations

import argparse
from pathlib import Path


def add_arguments(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "ablation",
        allow_abbrev=False,
        help="train every lever of an ablation file x its seeds (skipping finished fits), then "
        "write the ablation tables (Markdown, CSV; the headline split, the paper's protocol, the "
        "offline stage) against the Expert on the same episodes",
    )
    parser.add_argument(
        "--config", required=True, type=Path, help="e.g. configs/ablation/quickstart.yaml"
    )
    parser.add_argument("--out", required=True, type=Path, help="folder of the table and fit logs")
    parser.add_argument("--dataset", type=Path, default=None, help="replaces the file's dataset")
    parser.add_argument(
        "--table-only", action="store_true", help="write the table from the finished fits only"
    )
    parser.set_defaults(func=ablation_command)


def ablation_command(args: argparse.Namespace) -> int:
    # torch, Lightning and MLflow load only for this command: they take seconds to import.
    from activeview.study.ablation import load_ablation, run_ablation, write_ablation

    spec = load_ablation(args.config, args.dataset)
    failed = (
        []
        if args.table_only
        else [o for o in run_ablation(spec, args.out) if o.status != "finished"]
    )
    tables = write_ablation(spec, args.out)
    if not tables:
        print("no fit of this ablation has finished yet: nothing to tabulate")
        return 1
    print(tables[0].markdown())
    print(f"wrote {', '.join(str(args.out / t.name) + '.md' for t in tables)} (and .csv)")
    return 1 if failed else 0
