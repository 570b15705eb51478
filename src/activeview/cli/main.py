"""Entry point of the ``activeview`` command: one subcommand per job."""

from __future__ import annotations

import argparse
import sys
from functools import partial

from activeview.cli import ablation, dataset, detector, evaluate, quickstart, reproduce
from activeview.utils.errors import UserError, describe_os_error


def fit_command(args: list[str]) -> int:
    from activeview.cli.fit import fit  # Lightning and MLflow load only for training
    from activeview.training.signals import TrainingStopped

    try:
        fit(args)
    except TrainingStopped as stop:  # SIGTERM or SIGINT: not finished, so never exit 0
        print(f"stopped: {stop}", file=sys.stderr)
        return stop.exit_code
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        allow_abbrev=False,
        prog="activeview",
        description="Active object detection with Decision Transformers.",
    )
    commands = parser.add_subparsers(dest="command", required=True)
    for module in (dataset, detector, evaluate, quickstart, reproduce, ablation):
        module.add_arguments(commands)
    commands.add_parser(
        "fit",
        allow_abbrev=False,
        help="train a policy from an experiment YAML: activeview fit --config <yaml> "
        "[--key value ...] (`activeview fit --help` lists every key)",
    )
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["fit"]:
        # LightningCLI parses everything after `fit` itself (configs, dotted overrides).
        run = partial(fit_command, argv[1:])
    else:
        args = build_parser().parse_args(argv)
        run = partial(args.func, args)
    try:
        return run()
    except UserError as error:  # anything else is a bug: its traceback stays
        print(f"error: {error}", file=sys.stderr)
        return 2
    except OSError as error:  # no space, read-only, a file in the way: the path and the fix
        print(f"error: {describe_os_error(error)}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
