"""Scene records: the primitives a floor plan is built from and the objects they form."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# Surface patterns the fragment shader knows; the renderer's shader uses the same numbers.
PLAIN, STRIPES, CHECKER, NOISE, WOOD, EMISSIVE = range(6)

SHAPES: tuple[str, ...] = ("box", "cylinder", "sphere")


@dataclass(frozen=True)
class Primitive:
    """An axis-aligned solid (box, upright elliptic cylinder or ellipsoid) inside ``lo``..``hi``."""

    shape: str
    lo: tuple[float, float, float]
    hi: tuple[float, float, float]
    color: tuple[float, float, float]
    color2: tuple[float, float, float]
    pattern: int = PLAIN
    pattern_scale: float = 4.0
    instance: int = 0  # 0 = room structure (walls, floor, ceiling)


@dataclass(frozen=True)
class SceneObject:
    """A target object (``label >= 0``) or a piece of furniture (``label == -1``)."""

    instance: int
    kind: str
    label: int
    lo: tuple[float, float, float]
    hi: tuple[float, float, float]
    blocks: bool

    @property
    def center(self) -> np.ndarray:
        return (np.asarray(self.lo) + np.asarray(self.hi)) / 2.0


@dataclass(frozen=True)
class Lighting:
    direction: tuple[float, float, float]  # towards the light, unit length
    ambient: float
    diffuse: float
    lamp_position: tuple[float, float, float]
    lamp_intensity: float
    tint: tuple[float, float, float]


@dataclass(frozen=True)
class FloorPlan:
    """One room: its outline, everything in it, and its lighting.

    ``size`` is the (x, y) extent of the room's bounding rectangle in metres; walls, an L-shape
    notch and partitions are primitives of instance 0 whose footprints block movement.
    Objects are ordered targets first: the target in slot ``k`` has instance id ``k + 1``.
    """

    category: str
    split: str
    index: int
    size: tuple[float, float]
    wall_height: float
    primitives: tuple[Primitive, ...]
    objects: tuple[SceneObject, ...]
    solid_footprints: tuple[tuple[float, float, float, float], ...]  # (x0, y0, x1, y1) walls
    lighting: Lighting

    @property
    def name(self) -> str:
        return f"{self.category}/{self.split}-{self.index:03d}"

    @property
    def targets(self) -> tuple[SceneObject, ...]:
        return tuple(obj for obj in self.objects if obj.label >= 0)

    def blocking_footprints(self) -> np.ndarray:
        """(K, 4) footprints ``(x0, y0, x1, y1)`` of everything the robot cannot pass through."""
        furniture = [(o.lo[0], o.lo[1], o.hi[0], o.hi[1]) for o in self.objects if o.blocks]
        return np.asarray(list(self.solid_footprints) + furniture, dtype=np.float64).reshape(-1, 4)
