"""What the dataset's integrity checks cost.

    python scripts/bench_integrity.py --dataset data/quickstart [--repeats 3]

Prints ``load_bank`` with and without its range checks (without and with images), the checks
alone, ``dataset verify`` and ``verify --deep``, and sha256 of every plan file (what checking
the checksums at every load would add). Each figure is the best of ``--repeats`` runs.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from pathlib import Path

from activeview.data import load_bank, loader
from activeview.data.inspect import verify_dataset
from activeview.data.storage import plan_path, read_manifest, read_plan
from activeview.data.validate import plan_problems
from activeview.utils.hashing import file_sha256


def best_of(repeats: int, run: Callable[[], object]) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        run()
        times.append(time.perf_counter() - start)
    return min(times)


def checks_only(root: Path) -> Callable[[], None]:
    manifest = read_manifest(root)
    world = manifest["world"]
    records = {name: read_plan(plan_path(root, name), images=False) for name in manifest["plans"]}

    def run() -> None:
        for name, record in records.items():
            plan_problems(
                record,
                name.split("/")[0],
                world["grid"]["n_headings"],
                world["camera"]["resolution"],
            )

    return run


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, allow_abbrev=False)
    parser.add_argument("--dataset", type=Path, required=True)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    root, repeats = args.dataset, args.repeats
    names = list(read_manifest(root)["plans"])
    bank = load_bank(root, images=False)
    print(f"{root}: {len(names)} plans, {bank.n_poses} poses")

    checked = {
        images: best_of(repeats, lambda i=images: load_bank(root, images=i))
        for images in (False, True)
    }
    real = loader.plan_problems
    loader.plan_problems = lambda *a: []
    try:
        bare = {
            images: best_of(repeats, lambda i=images: load_bank(root, images=i))
            for images in (False, True)
        }
    finally:
        loader.plan_problems = real
    for images in (False, True):
        cost = checked[images] - bare[images]
        print(
            f"load_bank(images={images}): {checked[images] * 1e3:.0f} ms with the checks, "
            f"{bare[images] * 1e3:.0f} ms without ({cost * 1e3:+.0f} ms, "
            f"{100 * cost / bare[images]:+.1f} %)"
        )
    alone = best_of(repeats, checks_only(root))
    print(
        f"range checks alone: {alone * 1e3:.1f} ms ({alone / bank.n_poses * 1e6:.2f} us per pose)"
    )
    print(f"dataset verify: {best_of(1, lambda: verify_dataset(root)):.2f} s")
    print(f"dataset verify --deep: {best_of(1, lambda: verify_dataset(root, deep=True)):.2f} s")
    size = sum(plan_path(root, name).stat().st_size for name in names)
    hashing = best_of(1, lambda: [file_sha256(plan_path(root, name)) for name in names])
    print(f"sha256 of every plan file: {hashing:.2f} s for {size / 1e6:.0f} MB")


if __name__ == "__main__":
    main()
