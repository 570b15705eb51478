"""The in-memory form of an interactive dataset: every pose of a set of floor plans in flat arrays.

Environments, policies and evaluation index these arrays with whole batches of pose indices, so a
step of 1024 episodes is a handful of numpy gathers. Pose indices are global to the bank; objects
are addressed per floor plan by a *slot* in ``[0, n_slots)`` (padding slots have class -1).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class Episodes:
    """Initial episodes: a start pose and a target object slot of that pose's floor plan."""

    pose: np.ndarray  # (E,) int64, global pose index
    slot: np.ndarray  # (E,) int16, target object slot in the pose's floor plan

    def __len__(self) -> int:
        return int(self.pose.shape[0])


@dataclass(frozen=True)
class SceneBank:
    """Flattened poses, transitions, observations and detector outcomes of several floor plans.

    Shapes use P poses, S object slots per plan, C object classes, D stored detections per pose.
    Headings are ``yaw = heading * 2*pi / n_headings`` counter-clockwise from the world +x axis.
    Boxes are normalised ``(x0, y0, x1, y1)`` in ``[0, 1]`` image coordinates; all-zero = none.
    """

    plan_names: tuple[str, ...]  # "<category>/<split>-<index>", one per plan
    plan_category: np.ndarray  # (n_plans,) int16 index into catalog.CATEGORIES
    pose_offset: np.ndarray  # (n_plans + 1,) int64: plan p owns poses [offset[p], offset[p+1])
    pose_plan: np.ndarray  # (P,) int32
    pose_cell: np.ndarray  # (P, 2) int16 grid (row, col)
    pose_heading: np.ndarray  # (P,) int8
    pose_xy: np.ndarray  # (P, 2) float32 camera position in metres
    next_pose: np.ndarray  # (P, 7) int32 global pose reached by each action
    object_class: np.ndarray  # (n_plans, S) int16, -1 for an empty slot
    object_xyz: np.ndarray  # (n_plans, S, 3) float32 object centre in metres (z up)
    reward: np.ndarray  # (P, S) float32: the paper's delta for each target object
    target_box: np.ndarray  # (P, S, 4) float32: the rewarded detection's box
    gt_box: np.ndarray  # (P, S, 4) float32: box of the object's visible pixels
    visible_pixels: np.ndarray  # (P, S) int32
    visible_fraction: np.ndarray  # (P, S) float32: visible / unoccluded in-view pixels
    matched_detections: np.ndarray  # (P, S) int16: confident same-class detections at IoU >= .5
    class_detections: np.ndarray  # (P, C) int16: confident detections per class
    det_boxes: np.ndarray  # (P, D, 4) float32, every stored detection
    det_labels: np.ndarray  # (P, D) int16, -1 for padding
    det_scores: np.ndarray  # (P, D) float32
    episodes: Episodes
    n_headings: int
    cell_size: float
    rgb: np.ndarray | None = None  # (P, H, W, 3) uint8, None when loaded without images
    depth: np.ndarray | None = None  # (P, H, W) float16 metres
    # Frozen encoders' (P, F) float16 features by encoder name (data/features.py).
    features: dict[str, np.ndarray] = field(default_factory=dict)
    root: str | None = None  # the dataset directory it was loaded from, if any

    @property
    def n_poses(self) -> int:
        return int(self.pose_plan.shape[0])

    @property
    def n_plans(self) -> int:
        return len(self.plan_names)

    @property
    def n_slots(self) -> int:
        return int(self.object_class.shape[1])

    @property
    def has_images(self) -> bool:
        return self.rgb is not None and self.depth is not None

    @property
    def image_size(self) -> tuple[int, int]:
        """(height, width) of the stored RGB views."""
        if self.rgb is None:
            raise ValueError("this scene bank was loaded without images (load with images=True)")
        return int(self.rgb.shape[1]), int(self.rgb.shape[2])

    @property
    def depth_size(self) -> tuple[int, int]:
        """(height, width) of the stored depth views (loaded at their own size, or RGB's)."""
        if self.depth is None:
            raise ValueError("this scene bank was loaded without images (load with images=True)")
        return int(self.depth.shape[1]), int(self.depth.shape[2])

    def plan_poses(self, plan: int) -> slice:
        return slice(int(self.pose_offset[plan]), int(self.pose_offset[plan + 1]))

    def episode_plan(self) -> np.ndarray:
        """(E,) floor plan of every initial episode."""
        return self.pose_plan[self.episodes.pose]

    def target_class(self, pose: np.ndarray, slot: np.ndarray) -> np.ndarray:
        """Class of the target object ``slot`` in the floor plan of each ``pose``."""
        return self.object_class[self.pose_plan[pose], slot]
