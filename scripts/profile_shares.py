"""Shares of a py-spy profile's samples by function: where a whole fit's time goes.

    py-spy record -r 20 -f raw -o fit.txt -- activeview fit --config ...
    python scripts/profile_shares.py fit.txt --frame "Closure.closure" --frame "rollout ("

Reads py-spy's ``raw`` format (one collapsed stack per line: frames joined by ``;``, then a
space and the stack's sample count; a frame is ``function (file:line)``). For each ``--frame``
(a substring of ``function (file)``, line numbers dropped) it prints the share of all samples
whose stack holds a matching frame, each stack counted once however often it matches: the
inclusive share, as a flame graph's width. Then the ``--top`` frames by self share (the
innermost frame of each stack).
"""

from __future__ import annotations

import argparse
import re
from collections import Counter
from collections.abc import Iterable
from pathlib import Path

LINE_NUMBER = re.compile(r":\d+\)$")


def read_stacks(lines: Iterable[str]) -> list[tuple[list[str], int]]:
    """(frames, samples) per collapsed stack, frames outermost first, without line numbers."""
    stacks = []
    for line in lines:
        stack, _, count = line.rstrip("\n").rpartition(" ")
        if not stack:
            continue
        frames = [LINE_NUMBER.sub(")", frame) for frame in stack.split(";")]
        stacks.append((frames, int(count)))
    return stacks


def inclusive_share(stacks: list[tuple[list[str], int]], pattern: str) -> float:
    """Share of the samples whose stack has a frame containing ``pattern``."""
    total = sum(count for _, count in stacks)
    hit = sum(count for frames, count in stacks if any(pattern in frame for frame in frames))
    return hit / total if total else 0.0


def self_shares(stacks: list[tuple[list[str], int]]) -> list[tuple[str, float]]:
    """Innermost frames by share of the samples, largest first."""
    total = sum(count for _, count in stacks)
    counts: Counter[str] = Counter()
    for frames, count in stacks:
        counts[frames[-1]] += count
    return [(frame, count / total) for frame, count in counts.most_common()]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("profile", type=Path, help="py-spy record -f raw output")
    parser.add_argument("--frame", action="append", default=[], help="substring of a frame")
    parser.add_argument("--top", type=int, default=10, help="frames by self share")
    args = parser.parse_args()
    if not args.profile.is_file():
        parser.error(f"{args.profile}: no such profile; write one with py-spy record -f raw -o")
    stacks = read_stacks(args.profile.read_text().splitlines())
    print(f"{sum(count for _, count in stacks)} samples")
    for pattern in args.frame:
        print(f"{inclusive_share(stacks, pattern):6.1%}  {pattern}")
    print("self:")
    for frame, share in self_shares(stacks)[: args.top]:
        print(f"{share:6.1%}  {frame}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
