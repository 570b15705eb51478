"""Detector training and evaluation data: renders of random reachable poses with their GT boxes."""

from __future__ import annotations

import numpy as np
from tqdm import tqdm

from activeview.detection.training import DetectionSamples
from activeview.utils.errors import ConfigError
from activeview.world.annotate import annotate
from activeview.world.config import WorldConfig
from activeview.world.floorplan import generate_floorplan, plan_ids
from activeview.world.grid import build_pose_graph
from activeview.world.renderer import Renderer

# Objects with fewer visible pixels are not ground truth: too few to name even for a person.
MIN_VISIBLE_PIXELS = 12


def render_detection_samples(
    world: WorldConfig,
    split: str,
    n_views: int,
    seed: int,
    min_pixels: int = MIN_VISIBLE_PIXELS,
    progress: bool = True,
) -> DetectionSamples:
    """``n_views`` views spread evenly over the split's floor plans, poses drawn uniformly.

    Every target object with at least ``min_pixels`` visible pixels is a ground-truth box (the
    normalised box of its visible pixels); the rest of each image is background.
    """
    # Before rendering: once Mesa's LLVM is loaded into a process, loading triton's (which torch's
    # optimisers import on first use) crashes it, and detector training follows the renders.
    import torch._dynamo  # noqa: F401

    plans = [generate_floorplan(world, *plan_id) for plan_id in plan_ids(world, split)]
    if not plans:
        raise ConfigError(f"world {world.name!r} has no {split} floor plans: raise splits.{split}")
    rng = np.random.default_rng(seed)
    counts = [len(part) for part in np.array_split(np.arange(n_views), len(plans))]
    n_slots = max(len(plan.targets) for plan in plans)
    images, boxes, labels = [], [], []
    with Renderer(world.camera, max_targets=n_slots) as renderer:
        for plan, count in tqdm(
            list(zip(plans, counts, strict=True)), desc=f"render {split}", disable=not progress
        ):
            graph = build_pose_graph(plan, world.grid)
            poses = rng.choice(graph.n_poses, size=count, replace=count > graph.n_poses)
            renderer.load(plan)
            views = renderer.render(graph.pose_xy[poses], graph.pose_yaw[poses])
            truth = annotate(views.instance, views.unoccluded)
            pad = n_slots - len(plan.targets)
            plan_labels = np.array([target.label for target in plan.targets], np.int16)
            shown = truth.visible_pixels >= min_pixels
            images.append(views.rgb)
            boxes.append(np.pad(truth.gt_box * shown[..., None], ((0, 0), (0, pad), (0, 0))))
            labels.append(
                np.pad(np.where(shown, plan_labels, -1), ((0, 0), (0, pad)), constant_values=-1)
            )
    return DetectionSamples(
        images=np.concatenate(images),
        boxes=np.concatenate(boxes).astype(np.float32),
        labels=np.concatenate(labels).astype(np.int16),
    )
