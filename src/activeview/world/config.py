"""The world configuration: everything that decides which floor plans, poses and views exist."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from activeview.utils.config import from_mapping, load_yaml, stable_hash
from activeview.utils.errors import ConfigError
from activeview.world.catalog import CATEGORIES

SPLITS: tuple[str, ...] = ("train", "val", "test")
# Part of every world hash: bump it whenever floor plans, the pose grid, rendering or ground truth
# change, so datasets built by older code are refused on resume instead of silently mixed.
GENERATOR_VERSION = 1


def _within(key: str, value: float, lo: float, hi: float) -> None:
    if not lo <= value <= hi:
        raise ValueError(f"{key} must be in [{lo:g}, {hi:g}], got {value:g}")


@dataclass(frozen=True)
class SplitSizes:
    """Floor plans per category and split. A plan is identified by (category, split, index)."""

    train: int = 20
    val: int = 5
    test: int = 5

    def __post_init__(self) -> None:
        for split in SPLITS:
            if getattr(self, split) < 0:
                raise ValueError(f"splits.{split} must be >= 0")
        if self.train + self.val + self.test == 0:
            raise ValueError("splits must hold at least one floor plan")

    def size(self, split: str) -> int:
        return int(getattr(self, split))


@dataclass(frozen=True)
class GridConfig:
    """The robot's discrete pose space: square cells and evenly spaced headings."""

    cell_size: float = 0.30
    n_headings: int = 12
    robot_radius: float = 0.18

    def __post_init__(self) -> None:
        if self.cell_size <= 0:
            raise ValueError("grid.cell_size must be positive")
        if self.n_headings < 4 or self.n_headings % 4:
            raise ValueError("grid.n_headings must be a multiple of 4 (so strafes are exact)")
        _within("grid.robot_radius", self.robot_radius, 0.01, 1.0)


@dataclass(frozen=True)
class CameraConfig:
    """Pinhole camera on the robot; views are square ``resolution`` pixels."""

    resolution: int = 96
    fov_deg: float = 90.0
    height: float = 1.2
    pitch_deg: float = -10.0
    near: float = 0.05
    max_depth: float = 10.0

    def __post_init__(self) -> None:
        if self.resolution < 16 or self.resolution % 16:
            raise ValueError("camera.resolution must be a multiple of 16, at least 16")
        _within("camera.fov_deg", self.fov_deg, 20.0, 150.0)
        _within("camera.height", self.height, 0.2, 2.5)
        _within("camera.pitch_deg", self.pitch_deg, -60.0, 60.0)
        if not 0 < self.near < self.max_depth:
            raise ValueError("camera.near must be positive and below camera.max_depth")


@dataclass(frozen=True)
class LayoutConfig:
    """How crowded the procedural rooms are; scale factors apply to every category."""

    room_scale: float = 1.0
    clutter: float = 1.0
    partition_probability: float = 0.5
    l_shape_probability: float = 0.4

    def __post_init__(self) -> None:
        _within("layout.room_scale", self.room_scale, 0.5, 2.0)
        _within("layout.clutter", self.clutter, 0.0, 3.0)
        _within("layout.partition_probability", self.partition_probability, 0.0, 1.0)
        _within("layout.l_shape_probability", self.l_shape_probability, 0.0, 1.0)


@dataclass(frozen=True)
class EpisodeRules:
    """The paper's rules for initial poses (Section V-A)."""

    max_reward: float = 0.2
    min_box_area_at_300: float = 200.0
    min_distance: float = 3.0

    def __post_init__(self) -> None:
        _within("episodes.max_reward", self.max_reward, 0.0, 1.0)
        if self.min_box_area_at_300 < 0 or self.min_distance < 0:
            raise ValueError("episodes.min_box_area_at_300 and min_distance must be >= 0")

    def min_box_area(self, resolution: int) -> float:
        """The area threshold in pixels at ``resolution`` (the paper's 200 px is at 300x300)."""
        return self.min_box_area_at_300 * (resolution / 300.0) ** 2


@dataclass(frozen=True)
class DetectorConfig:
    """The frozen detector that produces the rewards ("builtin": the weights in the package)."""

    weights: str = "builtin"
    score_threshold: float = 0.05
    max_detections: int = 16
    batch_size: int = 64

    def __post_init__(self) -> None:
        if not 0.0 <= self.score_threshold < 1.0:
            raise ValueError("detector.score_threshold must be in [0, 1)")
        if self.max_detections < 1 or self.batch_size < 1:
            raise ValueError("detector.max_detections and detector.batch_size must be >= 1")


@dataclass(frozen=True)
class WorldConfig:
    name: str = "default"
    seed: int = 0
    categories: tuple[str, ...] = CATEGORIES
    splits: SplitSizes = field(default_factory=SplitSizes)
    grid: GridConfig = field(default_factory=GridConfig)
    camera: CameraConfig = field(default_factory=CameraConfig)
    layout: LayoutConfig = field(default_factory=LayoutConfig)
    episodes: EpisodeRules = field(default_factory=EpisodeRules)
    detector: DetectorConfig = field(default_factory=DetectorConfig)

    def __post_init__(self) -> None:
        if not self.categories:
            raise ValueError("categories must name at least one room category")
        for category in self.categories:
            if category not in CATEGORIES:
                raise ValueError(
                    f"unknown category {category!r} in categories: "
                    f"expected some of {', '.join(CATEGORIES)}"
                )
        if len(set(self.categories)) != len(self.categories):
            raise ValueError("categories must not repeat")

    def scene_hash(self) -> str:
        """Hash of what decides the views and rewards; the detector counts by its own checksum."""
        return stable_hash(self._scene_content())

    def split_hash(self, split: str) -> str:
        """Hash of what decides one split's plans (``train``, ``val`` or ``test``): a plan
        depends on its category, split and index alone, so the other splits' sizes are left
        out, and two worlds with equal hashes hold the same plans of that split."""
        content = self._scene_content()
        content["splits"] = {split: content["splits"][split]}
        return stable_hash(content)

    def _scene_content(self) -> dict[str, Any]:
        content = dataclasses.asdict(self)
        content.pop("name")
        for key in ("weights", "batch_size"):
            content["detector"].pop(key)
        content["generator_version"] = GENERATOR_VERSION
        return content


def load_world_config(path: str | Path) -> WorldConfig:
    """Read a world YAML; unknown keys and impossible values are reported with their key."""
    data = load_yaml(path)
    try:
        return from_mapping(WorldConfig, data, "world")
    except ConfigError as error:
        raise ConfigError(f"{path}: {error}") from None
