"""Shared test fixtures."""

from __future__ import annotations

import os
import shutil
import sys
from collections.abc import Callable
from dataclasses import fields
from pathlib import Path

import numpy as np
import pytest

# Before any test renders in-process: once Mesa's LLVM is loaded, loading triton's (which torch's
# optimisers import on first use) crashes the process (activeview.data.build.check_renderer).
import torch._dynamo  # noqa: F401

from activeview.data.bank import Episodes, SceneBank
from activeview.detection.reward import CONFIDENT_SCORE
from activeview.world.catalog import CATEGORIES, CATEGORY_TARGETS, OBJECT_CLASSES

# --- Synthetic scene bank (tests/envs, tests/policies, tests/evaluation) -----------------------
#
# Square rooms of GRID x GRID cells with a 2x2 table, N_HEADINGS headings per cell and two
# objects against walls plus an empty slot. Moves go to the nearest of
# the 8 neighbouring cells along the move's direction and fail into walls and the table. The
# detector's score peaks at about PEAK_DISTANCE in front of an object, vanishes outside the field
# of view, behind the table and too close; a few confident false positives keep precision < 1.

GRID = 7
CELL = 0.5  # metres
N_HEADINGS = 12
IMAGE_HW = (8, 10)
FOV = np.pi / 2
PEAK_DISTANCE = 1.5
SYNTHETIC_PLANS = (("bathroom", "train"), ("bathroom", "test"), ("bedroom", "test"))


def _table_corner(rng: np.random.Generator) -> tuple[int, int]:
    return int(rng.integers(2, GRID - 3)), int(rng.integers(2, GRID - 3))


def _synthetic_plan(category: str, rng: np.random.Generator) -> dict[str, np.ndarray]:
    """Poses, transitions (plan-local) and per-slot detector outcomes of one room."""
    free = np.ones((GRID, GRID), dtype=bool)
    top, left = _table_corner(rng)
    free[top : top + 2, left : left + 2] = False
    cells = np.argwhere(free)  # row-major: row ~ y, column ~ x
    cell_index = np.full((GRID, GRID), -1)
    cell_index[free] = np.arange(len(cells))

    pose_cell = np.repeat(cells, N_HEADINGS, axis=0)
    heading = np.tile(np.arange(N_HEADINGS), len(cells))
    pose = np.arange(len(pose_cell))
    xy = (pose_cell[:, ::-1] + 0.5) * CELL
    yaw = heading * 2 * np.pi / N_HEADINGS

    next_pose = np.empty((len(pose), 7), dtype=np.int64)
    for action, turn in enumerate((0.0, np.pi, np.pi / 2, -np.pi / 2)):
        octant = np.round((yaw + turn) / (np.pi / 4)).astype(np.int64) % 8
        step = np.stack([np.sin(octant * np.pi / 4), np.cos(octant * np.pi / 4)], axis=1)
        target = pose_cell + np.round(step).astype(np.int64)
        inside = np.all((target >= 0) & (target < GRID), axis=1)
        target_cell = np.where(
            inside, cell_index[target[:, 0].clip(0, GRID - 1), target[:, 1].clip(0, GRID - 1)], -1
        )
        moved = target_cell * N_HEADINGS + heading
        next_pose[:, action] = np.where(target_cell >= 0, moved, pose)
    next_pose[:, 4] = pose - heading + (heading + 1) % N_HEADINGS
    next_pose[:, 5] = pose - heading + (heading - 1) % N_HEADINGS
    next_pose[:, 6] = pose

    classes = list(CATEGORY_TARGETS[category])[:2]
    left_wall = np.array([0.0, rng.uniform(0.5, GRID - 0.5) * CELL])
    far_wall = np.array([rng.uniform(0.5, GRID - 0.5) * CELL, GRID * CELL])
    objects = np.stack([left_wall, far_wall])

    offset = objects[None, :, :] - xy[:, None, :]  # (P, 2 objects, 2)
    distance = np.hypot(offset[..., 0], offset[..., 1])
    bearing = np.arctan2(offset[..., 1], offset[..., 0]) - yaw[:, None]
    bearing = (bearing + np.pi) % (2 * np.pi) - np.pi
    # Line of sight: sample the segment up to the wall the object stands against.
    fractions = np.linspace(0.05, 0.95, 16)
    samples = xy[:, None, None, :] + fractions[None, None, :, None] * offset[:, :, None, :]
    sample_cell = np.floor(samples / CELL).astype(np.int64).clip(0, GRID - 1)
    clear = free[sample_cell[..., 1], sample_cell[..., 0]].all(axis=2)
    visible = clear & (np.abs(bearing) < FOV / 2) & (distance > 0.4)
    score = np.exp(-((distance - PEAK_DISTANCE) ** 2) / (2 * 0.7**2)) * np.cos(bearing) ** 2
    score = np.where(visible & (score > 0.05), score, 0.0)

    centre = 0.5 - bearing / FOV
    half = np.clip(0.25 / np.maximum(distance, 0.1), 0.03, 0.45)
    box = np.clip(
        np.stack([centre - half, 0.55 - half, centre + half, 0.55 + 1.2 * half], -1), 0, 1
    )
    gt_box = np.where(visible[..., None], box, 0.0)
    target_box = np.where((score > 0)[..., None], box, 0.0)

    n_slots = 3
    pad = ((0, 0), (0, n_slots - 2))
    false_positive = rng.random(len(pose)) < 0.15
    fp_box = np.tile([0.0, 0.0, 0.2, 0.2], (len(pose), 1))
    fp_box = np.where(false_positive[:, None], fp_box, 0.0)
    det_boxes = np.concatenate([target_box, fp_box[:, None]], axis=1)
    class_ids = np.array([OBJECT_CLASSES.index(name) for name in classes])
    det_labels = np.concatenate(
        [np.where(score > 0, class_ids, -1), np.where(false_positive, class_ids[0], -1)[:, None]], 1
    )
    det_scores = np.concatenate([score, np.where(false_positive, 0.7, 0.0)[:, None]], 1)

    confident = det_scores >= CONFIDENT_SCORE
    class_detections = np.stack(
        [(confident & (det_labels == c)).sum(1) for c in range(len(OBJECT_CLASSES))], 1
    )
    iou = _iou(det_boxes[:, None, :, :], gt_box[:, :, None, :])  # (P, objects, D)
    same_class = det_labels[:, None, :] == class_ids[None, :, None]
    matched = (confident[:, None, :] & same_class & (iou >= 0.5)).sum(2)
    area = (gt_box[..., 2] - gt_box[..., 0]) * (gt_box[..., 3] - gt_box[..., 1])

    episode_pose, episode_slot = np.nonzero((score < 0.2) & (distance > PEAK_DISTANCE))
    return {
        "pose_cell": pose_cell,
        "pose_heading": heading,
        "pose_xy": xy,
        "next_pose": next_pose,
        "object_class": np.pad(class_ids, (0, n_slots - 2), constant_values=-1),
        "object_xyz": np.pad(np.column_stack([objects, [0.8, 0.5]]), ((0, n_slots - 2), (0, 0))),
        "reward": np.pad(score, pad),
        "target_box": np.pad(target_box, (*pad, (0, 0))),
        "gt_box": np.pad(gt_box, (*pad, (0, 0))),
        "visible_pixels": np.pad(np.round(area * IMAGE_HW[0] * IMAGE_HW[1]), pad),
        "visible_fraction": np.pad(visible.astype(float), pad),
        "matched_detections": np.pad(matched, pad),
        "class_detections": class_detections,
        "det_boxes": det_boxes,
        "det_labels": det_labels,
        "det_scores": det_scores,
        "episode_pose": episode_pose,
        "episode_slot": episode_slot,
    }


def _iou(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    x0, y0 = np.maximum(a[..., 0], b[..., 0]), np.maximum(a[..., 1], b[..., 1])
    x1, y1 = np.minimum(a[..., 2], b[..., 2]), np.minimum(a[..., 3], b[..., 3])
    inter = np.clip(x1 - x0, 0, None) * np.clip(y1 - y0, 0, None)
    area_a = (a[..., 2] - a[..., 0]) * (a[..., 3] - a[..., 1])
    area_b = (b[..., 2] - b[..., 0]) * (b[..., 3] - b[..., 1])
    union = area_a + area_b - inter
    return np.divide(inter, union, out=np.zeros_like(inter), where=union > 0)


def build_synthetic_bank(seed: int = 0, image_hw: tuple[int, int] = IMAGE_HW) -> SceneBank:
    """A small, internally consistent SceneBank of SYNTHETIC_PLANS with random tiny views."""
    rng = np.random.default_rng(seed)
    plans = [_synthetic_plan(category, rng) for category, _ in SYNTHETIC_PLANS]
    sizes = np.array([len(plan["pose_heading"]) for plan in plans])
    offset = np.concatenate([[0], np.cumsum(sizes)])

    def stacked(key: str, dtype: type) -> np.ndarray:
        return np.concatenate([plan[key] for plan in plans]).astype(dtype)

    def global_poses(key: str, dtype: type) -> np.ndarray:
        shifted = [plan[key] + first for plan, first in zip(plans, offset[:-1], strict=True)]
        return np.concatenate(shifted).astype(dtype)

    n_poses = int(offset[-1])
    height, width = image_hw
    return SceneBank(
        plan_names=tuple(f"{category}/{split}-000" for category, split in SYNTHETIC_PLANS),
        plan_category=np.array([CATEGORIES.index(c) for c, _ in SYNTHETIC_PLANS], dtype=np.int16),
        pose_offset=offset.astype(np.int64),
        pose_plan=np.repeat(np.arange(len(plans)), sizes).astype(np.int32),
        pose_cell=stacked("pose_cell", np.int16),
        pose_heading=stacked("pose_heading", np.int8),
        pose_xy=stacked("pose_xy", np.float32),
        next_pose=global_poses("next_pose", np.int32),
        object_class=np.stack([plan["object_class"] for plan in plans]).astype(np.int16),
        object_xyz=np.stack([plan["object_xyz"] for plan in plans]).astype(np.float32),
        reward=stacked("reward", np.float32),
        target_box=stacked("target_box", np.float32),
        gt_box=stacked("gt_box", np.float32),
        visible_pixels=stacked("visible_pixels", np.int32),
        visible_fraction=stacked("visible_fraction", np.float32),
        matched_detections=stacked("matched_detections", np.int16),
        class_detections=stacked("class_detections", np.int16),
        det_boxes=stacked("det_boxes", np.float32),
        det_labels=stacked("det_labels", np.int16),
        det_scores=stacked("det_scores", np.float32),
        episodes=Episodes(
            pose=global_poses("episode_pose", np.int64),
            slot=stacked("episode_slot", np.int16),
        ),
        n_headings=N_HEADINGS,
        cell_size=CELL,
        rgb=rng.integers(0, 256, size=(n_poses, height, width, 3), dtype=np.uint8),
        depth=rng.uniform(0.2, 12.0, size=(n_poses, height, width)).astype(np.float16),
    )


def _read_only(bank: SceneBank) -> SceneBank:
    # Code under test must never write into the shared bank.
    for array in [getattr(bank, f.name) for f in fields(bank)] + [
        bank.episodes.pose,
        bank.episodes.slot,
    ]:
        if isinstance(array, np.ndarray):
            array.flags.writeable = False
    return bank


@pytest.fixture(scope="session")
def trajectories(scene_bank):
    """40 random-policy trajectories of the synthetic bank (varied actions and rewards)."""
    from activeview.envs.batched import BatchedEnv
    from activeview.envs.episodes import select_episodes
    from activeview.evaluation.rollout import rollout
    from activeview.policies import make_policy
    from activeview.training.buffer import Trajectories

    ids = select_episodes(scene_bank, split="test")[:40]
    env = BatchedEnv(scene_bank, horizon=10, images=False)
    records = rollout(make_policy("random"), env, ids, np.random.SeedSequence(3))
    return Trajectories.from_rollout(records, scene_bank)


@pytest.fixture(scope="session")
def scene_bank() -> SceneBank:
    """The scene bank of the env, policy and evaluation tests (read-only, shared by all).

    The tests only assume what any valid bank satisfies, so this may become a real tiny dataset.
    """
    return _read_only(build_synthetic_bank())


# --- A real tiny dataset and MLflow stores (tests/training, tests/cli) --------------------------


@pytest.fixture(scope="session")
def tiny_dataset(tmp_path_factory) -> Path:
    """The tiny world built with the shipped detector: real rewards, seconds to build."""
    from activeview.data.build import build_dataset
    from activeview.world.config import load_world_config

    out = tmp_path_factory.mktemp("tiny") / "dataset"
    build_dataset(load_world_config("configs/world/tiny.yaml"), out, workers=2, progress=False)
    return out


@pytest.fixture(scope="session")
def empty_mlflow_db(tmp_path_factory) -> Path:
    """An empty embedded MLflow database, made once: a new one runs MLflow's migrations (~7 s)."""
    from mlflow.tracking import MlflowClient

    database = tmp_path_factory.mktemp("mlflow-template") / "mlflow.db"
    MlflowClient(f"sqlite:///{database}").search_experiments()
    return database


@pytest.fixture
def mlflow_root(tmp_path, empty_mlflow_db) -> Path:
    """A fresh ``tracking.root`` holding an empty store (a copy of ``empty_mlflow_db``)."""
    root = tmp_path / "mlruns"
    root.mkdir()
    shutil.copy(empty_mlflow_db, root / "mlflow.db")
    return root


TINY_EXPERIMENT = Path(__file__).resolve().parents[1] / "configs" / "experiment" / "tiny.yaml"


@pytest.fixture(scope="session")
def tiny_args() -> Callable[[Path, Path], list[str]]:
    """``activeview fit`` arguments of the tiny experiment on a dataset and a tracking root."""

    def args(dataset: Path, root: Path) -> list[str]:
        return ["--config", str(TINY_EXPERIMENT), "--data.dataset", str(dataset)] + [
            "--tracking.root",
            str(root),
        ]

    return args


@pytest.fixture(scope="session")
def target_only() -> list[str]:
    """Overrides that switch both image encoders off (the fastest model)."""
    return [
        "--model.init_args.observation.rgb",
        "null",
        "--model.init_args.observation.depth",
        "null",
    ]


@pytest.fixture(autouse=True)
def _isolated_tracking_uri():
    """MLFlowLogger exports ``MLFLOW_TRACKING_URI`` process-wide (``mlflow.set_tracking_uri``):
    undo it after each test, or the next test's runs would go to this test's store."""
    before = os.environ.get("MLFLOW_TRACKING_URI")
    yield
    mlflow = sys.modules.get("mlflow")
    if mlflow is not None:
        mlflow.set_tracking_uri(before)
    if before is None:
        os.environ.pop("MLFLOW_TRACKING_URI", None)
    else:
        os.environ["MLFLOW_TRACKING_URI"] = before
