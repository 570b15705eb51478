"""Procedural floor plans: a deterministic room per (world seed, category, split, index).

Each category has a recipe: wall-aligned furniture typical of the room, its target objects (some
standing on furniture), and free-standing clutter (shelves, screens, cabinets, pillars) that blocks
movement and occludes. Rooms may be L-shaped or split by a partition wall.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from activeview.world import furniture as fx
from activeview.world.catalog import CATEGORIES, CATEGORY_TARGETS, OBJECT_CLASSES
from activeview.world.config import SPLITS, WorldConfig
from activeview.world.scene import (
    CHECKER,
    NOISE,
    PLAIN,
    STRIPES,
    WOOD,
    FloorPlan,
    Lighting,
    Primitive,
    SceneObject,
)

ROOM_SIZES: dict[str, tuple[tuple[float, float], tuple[float, float]]] = {
    "bathroom": ((4.2, 5.1), (4.8, 5.7)),
    "bedroom": ((4.8, 6.0), (5.4, 6.6)),
    "kitchen": ((4.8, 6.0), (5.4, 6.6)),
    "living_room": ((5.4, 6.9), (6.0, 7.5)),
}
WALL_THICKNESS = 0.2
OCCUPANCY_RESOLUTION = 0.05
MIN_FREE_FRACTION = 0.3
MAX_LAYOUT_ATTEMPTS = 20


def plan_rng(seed: int, category: str, split: str, index: int) -> np.random.Generator:
    """The random stream of one floor plan: independent of how many plans a world has."""
    return np.random.default_rng([seed, CATEGORIES.index(category), SPLITS.index(split), index])


@dataclass(frozen=True)
class _Placed:
    kind: str
    parts: list[fx.Part]
    lo: np.ndarray
    hi: np.ndarray
    on_floor: bool


@dataclass
class _Layout:
    """Mutable state while a room is furnished: placed primitives, objects and floor occupancy."""

    rng: np.random.Generator
    width: float
    depth: float
    occupancy: np.ndarray
    placed: list[_Placed] = field(default_factory=list)

    @property
    def n_targets(self) -> int:
        return sum(item.kind in OBJECT_CLASSES for item in self.placed)

    def _cells(self, lo: np.ndarray, hi: np.ndarray) -> tuple[slice, slice]:
        x0, y0 = np.floor(lo[:2] / OCCUPANCY_RESOLUTION).astype(int)
        x1, y1 = np.ceil(hi[:2] / OCCUPANCY_RESOLUTION).astype(int)
        return slice(max(y0, 0), max(y1, 0)), slice(max(x0, 0), max(x1, 0))

    def is_free(self, lo: np.ndarray, hi: np.ndarray, margin: float) -> bool:
        inside = lo[0] >= -1e-6 and lo[1] >= -1e-6
        if not inside or hi[0] > self.width + 1e-6 or hi[1] > self.depth + 1e-6:
            return False
        rows, cols = self._cells(lo - margin, hi + margin)
        return not self.occupancy[rows, cols].any()

    def mark(self, lo: np.ndarray, hi: np.ndarray) -> None:
        rows, cols = self._cells(lo, hi)
        self.occupancy[rows, cols] = True

    def add(
        self,
        kind: str,
        template: fx.Template,
        x: float,
        y: float,
        quarter: int,
        z: float = 0.0,
        margin: float = 0.05,
        on_floor: bool = True,
    ) -> tuple[np.ndarray, np.ndarray] | None:
        """Place ``template`` at (x, y, z) turned by ``quarter`` x 90 degrees, if there is room."""
        parts = [_transform(part, x, y, z, quarter) for part in template.parts]
        lo = np.min([p.lo for p in parts], axis=0)
        hi = np.max([p.hi for p in parts], axis=0)
        if on_floor and not self.is_free(lo, hi, margin):
            return None
        if on_floor:
            self.mark(lo, hi)
        self.placed.append(_Placed(kind, parts, lo, hi, on_floor))
        return lo, hi

    def against_wall(self, kind: str, template: fx.Template, tries: int = 40):
        """Back of the object to a random wall, front facing into the room."""
        lo, hi = template.extent
        half_w, half_d = (hi[0] - lo[0]) / 2, (hi[1] - lo[1]) / 2
        for _ in range(tries):
            wall = int(self.rng.integers(4))
            quarter = (0, 2, 3, 1)[wall]
            along = self.width if wall < 2 else self.depth
            if along < 2 * half_w + 0.1:
                continue
            t = self.rng.uniform(half_w + 0.05, along - half_w - 0.05)
            offset = half_d + 0.02 - (lo[1] + hi[1]) / 2
            x, y = {
                0: (t, offset),
                1: (t, self.depth - offset),
                2: (offset, t),
                3: (self.width - offset, t),
            }[wall]
            placed = self.add(kind, template, x, y, quarter)
            if placed is not None:
                return placed
        return None

    def free_standing(self, kind: str, template: fx.Template, margin: float, tries: int = 40):
        """Anywhere on the floor, any quarter-turn, keeping ``margin`` to its neighbours."""
        lo, hi = template.extent
        reach = float(np.max(np.abs(np.concatenate([lo[:2], hi[:2]]))))
        for _ in range(tries):
            x = self.rng.uniform(reach, self.width - reach)
            y = self.rng.uniform(reach, self.depth - reach)
            placed = self.add(kind, template, x, y, int(self.rng.integers(4)), margin=margin)
            if placed is not None:
                return placed
        return None

    def on_top(self, kind: str, template: fx.Template, support: tuple[np.ndarray, np.ndarray]):
        """Stand ``template`` on a support's top surface, within its footprint."""
        lo_s, hi_s = support
        lo, hi = template.extent
        quarter = int(self.rng.integers(4))
        half = np.abs(_rotate_xy(np.stack([lo[:2], hi[:2]]), quarter)).max(axis=0)
        room = (hi_s[:2] - lo_s[:2]) / 2 - half
        if (room < 0).any():
            return None
        centre = (lo_s[:2] + hi_s[:2]) / 2 + self.rng.uniform(-room, room)
        return self.add(
            kind, template, centre[0], centre[1], quarter, z=float(hi_s[2]), on_floor=False
        )


def _rotate_xy(points: np.ndarray, quarter: int) -> np.ndarray:
    """Rotate (..., 2) points by ``quarter`` x 90 degrees counter-clockwise."""
    x, y = points[..., 0], points[..., 1]
    for _ in range(quarter % 4):
        x, y = -y, x
    return np.stack([x, y], axis=-1)


def _transform(part: fx.Part, x: float, y: float, z: float, quarter: int) -> fx.Part:
    corners = _rotate_xy(np.array([part.lo[:2], part.hi[:2]]), quarter)
    lo_xy, hi_xy = corners.min(axis=0), corners.max(axis=0)
    lo = (lo_xy[0] + x, lo_xy[1] + y, part.lo[2] + z)
    hi = (hi_xy[0] + x, hi_xy[1] + y, part.hi[2] + z)
    return fx.Part(part.shape, lo, hi, part.color, part.color2, part.pattern, part.pattern_scale)


def _room_shell(
    rng: np.random.Generator, width: float, depth: float, height: float, config: WorldConfig
):
    """Floor, ceiling, walls, an optional L-shape notch and partition: instance-0 primitives."""
    floor_color = fx.pick(rng, fx.WOODS + [(0.6, 0.6, 0.58), (0.45, 0.4, 0.38), (0.3, 0.32, 0.4)])
    floor_pattern = int(rng.choice([WOOD, CHECKER, NOISE, PLAIN, STRIPES]))
    wall_color = fx.pick(rng, fx.WHITES + [(0.8, 0.75, 0.6), (0.6, 0.7, 0.75), (0.75, 0.6, 0.55)])
    wall_pattern = int(rng.choice([PLAIN, PLAIN, STRIPES, NOISE]))
    t = WALL_THICKNESS
    shell = [
        ((-t, -t, -0.05), (width + t, depth + t, 0.0), floor_color, floor_pattern, 2.5),
        ((-t, -t, height), (width + t, depth + t, height + 0.05), (0.93, 0.93, 0.9), PLAIN, 1.0),
        ((-t, -t, 0), (width + t, 0, height), wall_color, wall_pattern, 3.0),
        ((-t, depth, 0), (width + t, depth + t, height), wall_color, wall_pattern, 3.0),
        ((-t, 0, 0), (0, depth, height), wall_color, wall_pattern, 3.0),
        ((width, 0, 0), (width + t, depth, height), wall_color, wall_pattern, 3.0),
    ]
    solids: list[tuple[float, float, float, float]] = []
    if rng.random() < config.layout.l_shape_probability:
        nw, nd = width * rng.uniform(0.25, 0.4), depth * rng.uniform(0.25, 0.4)
        corner_x, corner_y = rng.integers(2), rng.integers(2)
        x0 = width - nw if corner_x else 0.0
        y0 = depth - nd if corner_y else 0.0
        shell.append(((x0, y0, 0), (x0 + nw, y0 + nd, height), wall_color, wall_pattern, 3.0))
        solids.append((x0, y0, x0 + nw, y0 + nd))
    if rng.random() < config.layout.partition_probability:
        length = rng.uniform(0.35, 0.55)
        along_x = rng.random() < 0.5
        span, across = (depth, width) if along_x else (width, depth)
        at = across * rng.uniform(0.35, 0.65)
        start = 0.0 if rng.random() < 0.5 else span * (1 - length)
        lo2, hi2 = (at - 0.06, start), (at + 0.06, start + span * length)
        if not along_x:
            lo2, hi2 = lo2[::-1], hi2[::-1]
        part_height = height if rng.random() < 0.6 else rng.uniform(1.3, 1.8)
        shell.append(
            ((lo2[0], lo2[1], 0), (hi2[0], hi2[1], part_height), wall_color, wall_pattern, 3.0)
        )
        solids.append((lo2[0], lo2[1], hi2[0], hi2[1]))
    primitives = [
        Primitive("box", lo, hi, color, fx.shade(color, 0.75), pattern, scale, 0)
        for lo, hi, color, pattern, scale in shell
    ]
    return primitives, solids


def _count(rng: np.random.Generator, category: str, kind: str) -> int:
    return int(rng.integers(1, CATEGORY_TARGETS[category][kind] + 1))


def _clutter(layout: _Layout, amount: float) -> None:
    """Free-standing occluders: the reason a straight approach so often fails."""
    rng = layout.rng
    area = layout.width * layout.depth
    for _ in range(int(rng.poisson(amount * area / 9.0))):
        kind = str(rng.choice(["shelf", "screen", "cabinet", "pillar", "boxes"]))
        if kind == "shelf":
            w, h = rng.uniform(0.8, 1.6), rng.uniform(1.3, 2.0)
            template = fx.shelf(rng, w, rng.uniform(0.3, 0.45), h)
        elif kind == "screen":
            template = fx.cabinet(rng, rng.uniform(1.0, 1.8), 0.06, rng.uniform(1.3, 1.9))
        elif kind == "cabinet":
            template = fx.cabinet(
                rng, rng.uniform(0.6, 1.2), rng.uniform(0.4, 0.6), rng.uniform(0.8, 1.4)
            )
        elif kind == "pillar":
            r = rng.uniform(0.15, 0.25)
            template = fx.Template(
                (fx.box((-r, -r, 0), (r, r, 2.6), fx.pick(rng, fx.WHITES), shape="cylinder"),)
            )
        else:
            template = fx.cabinet(
                rng, rng.uniform(0.5, 0.8), rng.uniform(0.5, 0.8), rng.uniform(0.6, 1.1)
            )
        layout.free_standing(kind, template, margin=0.45)


def _bathroom(layout: _Layout, category: str) -> None:
    rng = layout.rng
    layout.against_wall("bathtub", fx.bathtub(rng))
    layout.against_wall("toilet", fx.toilet(rng))
    for _ in range(_count(rng, category, "sink")):
        layout.against_wall("sink", fx.sink(rng))
    layout.against_wall(
        "cabinet", fx.cabinet(rng, rng.uniform(0.5, 1.0), 0.4, rng.uniform(1.0, 1.9))
    )
    layout.free_standing("plant", fx.plant(rng), margin=0.3)
    if rng.random() < 0.7:
        layout.free_standing("lamp", fx.lamp(rng), margin=0.3)


def _bedroom(layout: _Layout, category: str) -> None:
    rng = layout.rng
    layout.against_wall("bed", fx.bed(rng))
    lamps = _count(rng, category, "lamp")
    for _ in range(lamps):
        stand = layout.against_wall("nightstand", fx.cabinet(rng, 0.45, 0.4, 0.55))
        if stand is not None:
            layout.on_top("lamp", fx.lamp(rng, tall=False), stand)
    desk = layout.against_wall("desk", fx.table(rng, rng.uniform(1.0, 1.4), 0.6, 0.75))
    if desk is not None:
        layout.on_top("laptop", fx.laptop(rng), desk)
    layout.free_standing("chair", fx.chair(rng), margin=0.3)
    layout.against_wall("wardrobe", fx.cabinet(rng, rng.uniform(1.0, 1.6), 0.6, 2.0))
    stand = layout.against_wall("tv_stand", fx.cabinet(rng, rng.uniform(1.0, 1.5), 0.4, 0.5))
    if stand is not None:
        layout.on_top("television", fx.television(rng), stand)
    layout.free_standing("plant", fx.plant(rng), margin=0.3)


def _kitchen(layout: _Layout, category: str) -> None:
    rng = layout.rng
    layout.against_wall("fridge", fx.fridge(rng))
    layout.against_wall("stove", fx.stove(rng))
    layout.against_wall("sink", fx.sink(rng))
    counters = [
        layout.against_wall("counter", fx.cabinet(rng, rng.uniform(0.9, 1.8), 0.6, 0.9))
        for _ in range(int(rng.integers(2, 4)))
    ]
    counters = [c for c in counters if c is not None]
    island = layout.free_standing(
        "island", fx.cabinet(rng, rng.uniform(1.2, 1.8), 0.8, 0.9), margin=0.6
    )
    surfaces = counters + ([island] if island is not None else [])
    if surfaces:
        layout.on_top("microwave", fx.microwave(rng), surfaces[int(rng.integers(len(surfaces)))])
    dining = layout.free_standing(
        "table", fx.table(rng, rng.uniform(1.0, 1.4), 0.8, 0.75), margin=0.7
    )
    for _ in range(_count(rng, category, "chair")):
        if dining is not None:
            layout.free_standing("chair", fx.chair(rng), margin=0.1)
    if rng.random() < 0.5 and surfaces:
        layout.on_top("plant", fx.plant(rng, small=True), surfaces[0])
    else:
        layout.free_standing("plant", fx.plant(rng), margin=0.3)


def _living_room(layout: _Layout, category: str) -> None:
    rng = layout.rng
    sofa = layout.against_wall("sofa", fx.sofa(rng))
    if sofa is not None:
        layout.free_standing(
            "coffee_table", fx.table(rng, rng.uniform(0.9, 1.2), 0.6, 0.45), margin=0.35
        )
    stand = layout.against_wall("tv_stand", fx.cabinet(rng, rng.uniform(1.2, 1.8), 0.45, 0.5))
    if stand is not None:
        layout.on_top("television", fx.television(rng), stand)
    for _ in range(_count(rng, category, "armchair")):
        layout.free_standing("armchair", fx.armchair(rng), margin=0.3)
    layout.free_standing("lamp", fx.lamp(rng), margin=0.3)
    for _ in range(_count(rng, category, "plant")):
        layout.free_standing("plant", fx.plant(rng), margin=0.3)
    side = layout.against_wall("side_table", fx.table(rng, 0.7, 0.5, 0.7))
    if side is not None:
        layout.on_top("laptop", fx.laptop(rng), side)
    layout.against_wall(
        "bookshelf", fx.shelf(rng, rng.uniform(0.8, 1.6), 0.35, rng.uniform(1.6, 2.1))
    )


RECIPES: dict[str, Callable[[_Layout, str], None]] = {
    "bathroom": _bathroom,
    "bedroom": _bedroom,
    "kitchen": _kitchen,
    "living_room": _living_room,
}


def _lighting(rng: np.random.Generator, width: float, depth: float, height: float) -> Lighting:
    direction = np.array([rng.uniform(-0.6, 0.6), rng.uniform(-0.6, 0.6), rng.uniform(0.6, 1.0)])
    direction /= np.linalg.norm(direction)
    tint = fx.jitter(rng, (1.0, 0.96, 0.9), 0.06)
    lamp = (rng.uniform(0.3, 0.7) * width, rng.uniform(0.3, 0.7) * depth, height - 0.1)
    return Lighting(
        direction=tuple(direction.tolist()),
        ambient=float(rng.uniform(0.25, 0.45)),
        diffuse=float(rng.uniform(0.35, 0.6)),
        lamp_position=tuple(float(v) for v in lamp),
        lamp_intensity=float(rng.uniform(0.2, 0.6)),
        tint=tint,
    )


def generate_floorplan(config: WorldConfig, category: str, split: str, index: int) -> FloorPlan:
    """The floor plan (category, split, index) of a world; same inputs, same room."""
    rng = plan_rng(config.seed, category, split, index)
    (w_lo, w_hi), (d_lo, d_hi) = ROOM_SIZES[category]
    scale = config.layout.room_scale
    for _ in range(MAX_LAYOUT_ATTEMPTS):
        width = float(rng.uniform(w_lo, w_hi) * scale)
        depth = float(rng.uniform(d_lo, d_hi) * scale)
        height = float(rng.uniform(2.5, 2.9))
        shell, solids = _room_shell(rng, width, depth, height, config)
        shape = (
            int(np.ceil(depth / OCCUPANCY_RESOLUTION)),
            int(np.ceil(width / OCCUPANCY_RESOLUTION)),
        )
        layout = _Layout(rng, width, depth, np.zeros(shape, dtype=bool))
        for x0, y0, x1, y1 in solids:
            layout.mark(np.array([x0, y0]), np.array([x1, y1]))
        RECIPES[category](layout, category)
        _clutter(layout, config.layout.clutter)
        free = 1.0 - layout.occupancy.mean()
        if layout.n_targets and free >= MIN_FREE_FRACTION:
            return _assemble(
                category,
                split,
                index,
                (width, depth, height),
                shell,
                solids,
                layout,
                _lighting(rng, width, depth, height),
            )
    raise RuntimeError(f"could not lay out {category}/{split}-{index}: lower layout.clutter")


def _assemble(
    category: str,
    split: str,
    index: int,
    size: tuple[float, float, float],
    shell: list[Primitive],
    solids: list[tuple[float, float, float, float]],
    layout: _Layout,
    lighting: Lighting,
) -> FloorPlan:
    width, depth, height = size
    # Targets first, so that a target's slot k is instance k + 1.
    ordered = sorted(layout.placed, key=lambda item: item.kind not in OBJECT_CLASSES)
    primitives = list(shell)
    objects = []
    for instance, item in enumerate(ordered, start=1):
        label = OBJECT_CLASSES.index(item.kind) if item.kind in OBJECT_CLASSES else -1
        # Objects standing on furniture do not block the robot: their support already does.
        objects.append(
            SceneObject(
                instance,
                item.kind,
                label,
                tuple(map(float, item.lo)),
                tuple(map(float, item.hi)),
                item.on_floor,
            )
        )
        primitives += [
            Primitive(
                p.shape,
                tuple(map(float, p.lo)),
                tuple(map(float, p.hi)),
                p.color,
                p.color2,
                p.pattern,
                p.pattern_scale,
                instance,
            )
            for p in item.parts
        ]
    return FloorPlan(
        category,
        split,
        index,
        (width, depth),
        height,
        tuple(primitives),
        tuple(objects),
        tuple(solids),
        lighting,
    )


def plan_ids(config: WorldConfig, split: str | None = None) -> list[tuple[str, str, int]]:
    """(category, split, index) of every floor plan of the world, optionally of one split."""
    splits = SPLITS if split is None else (split,)
    return [
        (category, s, index)
        for category in config.categories
        for s in splits
        for index in range(config.splits.size(s))
    ]
