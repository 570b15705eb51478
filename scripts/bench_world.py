"""Benchmark the embedded world: rendering, dataset building and environment stepping.

    python scripts/bench_world.py [--world configs/world/default.yaml] [--dataset DIR]

Prints views rendered per second, views rendered + detected + stored per second (one process),
batched-env transitions per second at 1024 parallel episodes with and without image gathering,
the single env's step time next to gymnasium's CartPole-v1, and the transitions per second of
the single env and of the vector env at 1024 sub-envs (gymnasium's own step benchmarks), all
measured in the same run.
Without --dataset, a one-plan dataset is built in a temporary directory first.
"""

from __future__ import annotations

import argparse
import dataclasses
import tempfile
import time
from pathlib import Path

import gymnasium
import numpy as np
from gymnasium.utils.performance import benchmark_step, benchmark_vector_step

from activeview.data import load_bank
from activeview.data.build import build_dataset, build_floorplan
from activeview.data.storage import write_plan
from activeview.detection.checkpoint import detector_from_config
from activeview.envs import ENV_ID, BatchedEnv
from activeview.world.config import SplitSizes, load_world_config
from activeview.world.floorplan import generate_floorplan
from activeview.world.grid import build_pose_graph
from activeview.world.renderer import Renderer


def bench_render(config, views: int) -> float:
    plan = generate_floorplan(config, "living_room", "train", 0)
    graph = build_pose_graph(plan, config.grid)
    poses = np.resize(np.arange(graph.n_poses), views)
    with Renderer(config.camera) as renderer:
        renderer.load(plan)
        start = time.perf_counter()
        renderer.render(graph.pose_xy[poses], graph.pose_yaw[poses])
        return views / (time.perf_counter() - start)


def bench_build(config) -> tuple[float, int]:
    """Views per second of one process rendering, annotating, detecting and writing a plan."""
    import torch

    torch.set_num_threads(1)
    detector = detector_from_config(config.detector)
    with Renderer(config.camera) as renderer, tempfile.TemporaryDirectory() as tmp:
        one = dataclasses.replace(
            config, categories=("living_room",), splits=SplitSizes(train=1, val=0, test=0)
        )
        start = time.perf_counter()
        record = build_floorplan(one, renderer, detector, "living_room", "train", 0)
        write_plan(Path(tmp) / "plan.h5", record, {})
        elapsed = time.perf_counter() - start
    return len(record.pose_heading) / elapsed, len(record.pose_heading)


def bench_batched(bank, images: bool, n_envs: int, repeats: int) -> float:
    env = BatchedEnv(bank, images=images)
    rng = np.random.default_rng(0)
    ids = rng.integers(len(bank.episodes), size=n_envs)
    actions = rng.integers(7, size=(env.horizon, n_envs))
    start = time.perf_counter()
    for _ in range(repeats):
        env.reset(ids)
        for t in range(env.horizon):
            env.step(actions[t])
    return repeats * env.horizon * n_envs / (time.perf_counter() - start)


def step_time(env: gymnasium.Env, steps: int) -> float:
    env.reset(seed=0)
    env.action_space.seed(0)
    start = time.perf_counter()
    for _ in range(steps):
        _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        if terminated or truncated:
            env.reset()
    return (time.perf_counter() - start) / steps


def bench_vector_vs_single(bank, images: bool, n_envs: int, seconds: int) -> tuple[float, float]:
    """Transitions per second of ``gymnasium.make`` and of ``make_vec`` with ``n_envs``."""
    single = gymnasium.make(ENV_ID, bank=bank, images=images)
    vector = gymnasium.make_vec(
        ENV_ID, num_envs=n_envs, vectorization_mode="vector_entry_point", bank=bank, images=images
    )
    return (
        benchmark_step(single, target_duration=seconds, seed=0),
        benchmark_vector_step(vector, target_duration=seconds, seed=0),
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--world", default="configs/world/default.yaml")
    parser.add_argument("--dataset", type=Path, default=None)
    parser.add_argument("--views", type=int, default=2000)
    parser.add_argument("--envs", type=int, default=1024)
    args = parser.parse_args()
    config = load_world_config(args.world)

    print(f"world {config.name}, views {config.camera.resolution}x{config.camera.resolution}")
    print(f"render only:                     {bench_render(config, args.views):9.0f} views/s")
    rate, n = bench_build(config)
    print(f"render+detect+store (1 process): {rate:9.0f} views/s over {n} poses")

    with tempfile.TemporaryDirectory() as tmp:
        dataset = args.dataset
        if dataset is None:
            dataset = Path(tmp) / "bench"
            small = dataclasses.replace(
                config, categories=("living_room",), splits=SplitSizes(train=0, val=0, test=1)
            )
            build_dataset(small, dataset, workers=1, progress=False)
        bank = load_bank(dataset, splits=["test"])
        for images in (False, True):
            rate = bench_batched(bank, images, args.envs, repeats=5)
            print(
                f"batched env, {args.envs} episodes, images={images!s:<5}: "
                f"{rate:12.0f} transitions/s "
                f"({args.envs * 10 / rate * 1000:.1f} ms per {args.envs}-episode evaluation)"
            )
        ours = step_time(gymnasium.make(ENV_ID, bank=bank), 2000)
        cartpole = step_time(gymnasium.make("CartPole-v1"), 20000)
        print(
            f"single env step:  {ours * 1e6:8.1f} us   (CartPole-v1: {cartpole * 1e6:.1f} us, "
            f"ratio {ours / cartpole:.1f}x)"
        )
        for images in (False, True):
            single, vector = bench_vector_vs_single(bank, images, args.envs, seconds=3)
            print(
                f"vector env, {args.envs} sub-envs, images={images!s:<5}: "
                f"{vector:12.0f} transitions/s (single env {single:.0f}/s, "
                f"ratio {vector / single:.0f}x)"
            )


if __name__ == "__main__":
    main()
