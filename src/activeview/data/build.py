"""Build an interactive dataset: render every reachable pose of every floor plan, detect, reward.

Floor plans are independent, so they are built in parallel worker processes (each with its own
EGL context and single-threaded detector), can be split across machines with ``shard=(i, n)``,
and a rerun keeps the finished plans whose sha256 matches the manifest. The first error of any
worker (or a worker's death) stops them all and leaves no half-written file.
"""

from __future__ import annotations

import dataclasses
import multiprocessing as mp
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np
from tqdm import tqdm

from activeview.data.initial_episodes import initial_episodes
from activeview.data.storage import (
    MANIFEST,
    PARTIAL_SUFFIX,
    SCHEMA_VERSION,
    DatasetError,
    PlanRecord,
    plan_path,
    read_manifest,
    read_plan_attrs,
    write_manifest,
    write_plan,
)
from activeview.detection.checkpoint import detector_from_config
from activeview.detection.interface import Detections, Detector
from activeview.detection.reward import RewardTable, reward_table
from activeview.utils.errors import ConfigError
from activeview.utils.hashing import file_sha256
from activeview.world.annotate import Annotations, annotate
from activeview.world.catalog import OBJECT_CLASSES
from activeview.world.config import CameraConfig, WorldConfig
from activeview.world.floorplan import generate_floorplan, plan_ids
from activeview.world.grid import PoseGraph, build_pose_graph
from activeview.world.renderer import Renderer
from activeview.world.scene import FloorPlan

RENDER_CHUNK = 256  # views rendered, annotated and detected together


def plan_name(category: str, split: str, index: int) -> str:
    return f"{category}/{split}-{index:03d}"


class _Chunk(NamedTuple):
    rgb: np.ndarray
    depth: np.ndarray
    truth: Annotations
    detections: Detections
    rewards: RewardTable


def layout_arrays(plan: FloorPlan, graph: PoseGraph) -> dict[str, np.ndarray]:
    """The PlanRecord arrays that follow from the world config alone: poses, moves, objects."""
    objects = plan.objects
    return {
        "pose_cell": graph.pose_cell,
        "pose_heading": graph.pose_heading,
        "pose_xy": graph.pose_xy,
        "next_pose": graph.next_pose,
        "free": graph.free,
        "object_kind": np.array([obj.kind for obj in objects]),
        "object_label": np.array([obj.label for obj in objects], dtype=np.int16),
        "object_lo": np.array([obj.lo for obj in objects], dtype=np.float32),
        "object_hi": np.array([obj.hi for obj in objects], dtype=np.float32),
        "object_blocks": np.array([obj.blocks for obj in objects], dtype=bool),
    }


def target_centres(plan: FloorPlan) -> np.ndarray:
    return np.array([obj.center for obj in plan.targets], dtype=np.float32).reshape(-1, 3)


def build_floorplan(
    config: WorldConfig,
    renderer: Renderer,
    detector: Detector,
    category: str,
    split: str,
    index: int,
) -> PlanRecord:
    """Render, annotate, detect and reward every pose of one floor plan."""
    plan = generate_floorplan(config, category, split, index)
    graph = build_pose_graph(plan, config.grid)
    renderer.load(plan)
    labels = np.array([obj.label for obj in plan.targets], dtype=np.int16)
    xy, yaw = graph.pose_xy, graph.pose_yaw
    chunks = []
    for start in range(0, graph.n_poses, RENDER_CHUNK):
        views = renderer.render(xy[start : start + RENDER_CHUNK], yaw[start : start + RENDER_CHUNK])
        truth = annotate(views.instance, views.unoccluded)
        detections = detector.detect(views.rgb)
        rewards = reward_table(detections, truth.gt_box, labels, len(OBJECT_CLASSES))
        chunks.append(_Chunk(views.rgb, views.depth.astype(np.float16), truth, detections, rewards))

    def stack(get) -> np.ndarray:
        return np.concatenate([get(chunk) for chunk in chunks])

    gt_box = stack(lambda c: c.truth.gt_box)
    reward = stack(lambda c: c.rewards.reward)
    episode_pose, episode_slot = initial_episodes(
        reward, gt_box, xy, target_centres(plan), config.episodes, config.camera.resolution
    )
    return PlanRecord(
        **layout_arrays(plan, graph),
        rgb=stack(lambda c: c.rgb),
        depth=stack(lambda c: c.depth),
        gt_box=gt_box,
        visible_pixels=stack(lambda c: c.truth.visible_pixels),
        visible_fraction=stack(lambda c: c.truth.visible_fraction),
        det_boxes=stack(lambda c: c.detections.boxes),
        det_labels=stack(lambda c: c.detections.labels),
        det_scores=stack(lambda c: c.detections.scores),
        reward=reward,
        target_box=stack(lambda c: c.rewards.target_box),
        matched_detections=stack(lambda c: c.rewards.matched),
        class_detections=stack(lambda c: c.rewards.class_counts),
        episode_pose=episode_pose,
        episode_slot=episode_slot,
    )


def plan_attrs(
    config: WorldConfig, detector_checksum: str, category: str, split: str, index: int
) -> dict:
    return {
        "schema_version": SCHEMA_VERSION,
        "world_hash": config.scene_hash(),
        "detector_checksum": detector_checksum,
        "category": category,
        "split": split,
        "index": index,
        "n_headings": config.grid.n_headings,
        "cell_size": config.grid.cell_size,
        "resolution": config.camera.resolution,
    }


@dataclass(frozen=True)
class _Job:
    config: WorldConfig
    out: str
    category: str
    split: str
    index: int


_worker: dict = {}  # per worker process: the renderer and detector its first job made


def _worker_tools(config: WorldConfig) -> tuple[Renderer, Detector]:
    # Made by the first job rather than a pool initializer: a failing initializer is restarted
    # forever, while a job's exception reaches the parent and stops the build.
    if not _worker:
        import torch

        torch.set_num_threads(1)
        _worker["renderer"] = Renderer(config.camera)
        _worker["detector"] = detector_from_config(config.detector)
    return _worker["renderer"], _worker["detector"]


def _run_job(job: _Job) -> tuple[str, int]:
    renderer, detector = _worker_tools(job.config)
    record = build_floorplan(job.config, renderer, detector, job.category, job.split, job.index)
    name = plan_name(job.category, job.split, job.index)
    attrs = plan_attrs(job.config, detector.checksum, job.category, job.split, job.index)
    write_plan(plan_path(Path(job.out), name), record, attrs)
    return name, len(record.pose_heading)


def _check_existing(path: Path, expected: dict, sha256: str | None) -> None:
    """A finished plan is kept if its sha256 is the manifest's and its config and detector match."""
    if sha256 is not None and file_sha256(path) != sha256:
        raise DatasetError(
            f"{path} does not match the sha256 its manifest recorded (corrupt or modified): "
            "delete it and rerun `activeview dataset build` to rebuild that floor plan"
        )
    attrs = read_plan_attrs(path)
    for key, label in (
        ("schema_version", "dataset schema version"),
        ("world_hash", "world config"),
        ("detector_checksum", "detector weights"),
    ):
        if attrs.get(key) != expected[key]:
            raise DatasetError(
                f"{path} was built with a different {label} ({attrs.get(key)} != "
                f"{expected[key]}): build into a fresh --out directory, or rebuild with the "
                "config and detector this dataset was made with"
            )


def _recorded_checksums(out: Path) -> dict[str, str]:
    """The sha256 of each plan an earlier build recorded (none before its first manifest)."""
    if not (out / MANIFEST).is_file():
        return {}
    return {name: entry["sha256"] for name, entry in read_manifest(out)["plans"].items()}


def build_dataset(
    config: WorldConfig,
    out: Path,
    workers: int = 2,
    shard: tuple[int, int] = (0, 1),
    progress: bool = True,
) -> dict:
    """Build (or resume) the plans of this shard, then write the manifest of what exists.

    Finished plans are checked against the manifest's sha256 and kept; a renderer that cannot
    start fails here, before anything is written.
    """
    out = Path(out)
    index, count = shard
    if not 0 <= index < count:
        raise ConfigError(f"shard {index}/{count} is invalid: use --shard I/N with 0 <= I < N")
    detector_checksum = detector_from_config(config.detector).checksum
    recorded = _recorded_checksums(out)
    todo = []
    for category, split, i in plan_ids(config)[index::count]:
        name = plan_name(category, split, i)
        path = plan_path(out, name)
        if path.exists():
            expected = plan_attrs(config, detector_checksum, category, split, i)
            _check_existing(path, expected, recorded.get(name))
        else:
            todo.append(_Job(config, str(out), category, split, i))
    if todo:
        check_renderer(config.camera)
    out.mkdir(parents=True, exist_ok=True)
    if todo:
        _run_jobs(todo, workers, progress)
    return finalize_manifest(config, out, detector_checksum)


def check_renderer(camera: CameraConfig) -> None:
    """Start and close a renderer, so that no EGL or a size too large fails in one line before
    anything is written.

    In a fresh process, never this one: once Mesa's LLVM is loaded, loading triton's (which
    torch's optimisers import) crashes the process, and ``quickstart`` trains right after a build.
    """
    with ProcessPoolExecutor(1, mp_context=mp.get_context("spawn")) as pool:
        pool.submit(_start_renderer, camera).result()


def _start_renderer(camera: CameraConfig) -> None:
    Renderer(camera).close()


def _run_jobs(jobs: list[_Job], workers: int, progress: bool) -> None:
    """Build ``jobs`` in worker processes; the first failure stops every worker and is raised."""
    bar = tqdm(total=len(jobs), desc="floor plans", unit="plan", disable=not progress)
    views, start = 0, time.perf_counter()
    n_workers = max(1, min(workers, len(jobs)))
    pool = ProcessPoolExecutor(n_workers, mp_context=mp.get_context("spawn"))
    try:
        for name, n_views in _completed(pool, jobs):
            views += n_views
            bar.set_postfix(last=name, views_per_s=f"{views / (time.perf_counter() - start):.0f}")
            bar.update()
    except BaseException:
        _terminate(pool)
        for job in jobs:  # a killed worker leaves its plan half-written
            path = plan_path(Path(job.out), plan_name(job.category, job.split, job.index))
            path.with_name(path.name + PARTIAL_SUFFIX).unlink(missing_ok=True)
        raise
    finally:
        bar.close()
    pool.shutdown()


def _completed(pool: ProcessPoolExecutor, jobs: list[_Job]):
    """``(name, n_views)`` of each plan as it finishes; a worker's error is raised here."""
    futures = [pool.submit(_run_job, job) for job in jobs]
    try:
        for future in as_completed(futures):
            yield future.result()
    except BrokenProcessPool:
        raise DatasetError(
            "a dataset build worker died (killed, out of memory, or a crash in the renderer): "
            "finished floor plans are kept; rerun `activeview dataset build` to resume, with "
            "fewer --workers or a lower camera.resolution if it happens again"
        ) from None


def _terminate(pool: ProcessPoolExecutor) -> None:
    """Drop the queued plans and stop the running ones now, rather than after they finish."""
    processes = list((pool._processes or {}).values())  # no public way to stop them (3.11)
    pool.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        process.terminate()
    for process in processes:
        process.join()


def finalize_manifest(config: WorldConfig, out: Path, detector_checksum: str) -> dict:
    """Record every finished plan file with its checksum; ``complete`` once none is missing."""
    files, missing = {}, []
    for category, split, i in plan_ids(config):
        name = plan_name(category, split, i)
        path = plan_path(out, name)
        if path.exists():
            files[name] = {"sha256": file_sha256(path), "bytes": path.stat().st_size}
        else:
            missing.append(name)
    manifest = {
        "schema_version": SCHEMA_VERSION,
        "world": dataclasses.asdict(config),
        "world_hash": config.scene_hash(),
        "detector_checksum": detector_checksum,
        "plans": files,
        "missing": missing,
        "complete": not missing,
    }
    write_manifest(out, manifest)
    return manifest
