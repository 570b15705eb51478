"""Entry point of the ``activeview`` command: one subcommand per job."""

from __future__ import annotations

import argparse
import sys

from activeview.cli import dataset, evaluate, quickstart
from activeview.data.storage import DatasetError
from activeview.detection import cli as detector
from activeview.detection.checkpoint import DetectorWeightsError

# User-facing failures: reported in one line, without a traceback.
USER_ERRORS = (DatasetError, DetectorWeightsError, ValueError, FileNotFoundError)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="activeview", description="Active object detection with Decision Transformers."
    )
    commands = parser.add_subparsers(dest="command", required=True)
    for module in (dataset, detector, evaluate, quickstart):
        module.add_arguments(commands)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except USER_ERRORS as error:
        print(f"error: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
