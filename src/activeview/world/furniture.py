"""Shape templates: every object class and furniture kind as a few coloured, textured primitives.

A template is built in a local frame: footprint centred on the origin, width along x, depth along
y, the object's front facing +y, the floor (or the supporting surface) at z = 0. Sizes and colours
are drawn from class-typical ranges so that a detector must generalise across instances.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from activeview.world.scene import CHECKER, EMISSIVE, NOISE, PLAIN, STRIPES, WOOD

Color = tuple[float, float, float]


@dataclass(frozen=True)
class Part:
    shape: str
    lo: tuple[float, float, float]
    hi: tuple[float, float, float]
    color: Color
    color2: Color
    pattern: int = PLAIN
    pattern_scale: float = 4.0


@dataclass(frozen=True)
class Template:
    parts: tuple[Part, ...]

    @property
    def extent(self) -> tuple[np.ndarray, np.ndarray]:
        lo = np.min([p.lo for p in self.parts], axis=0)
        hi = np.max([p.hi for p in self.parts], axis=0)
        return lo, hi


def jitter(rng: np.random.Generator, base: Color, amount: float = 0.08) -> Color:
    return tuple(np.clip(np.asarray(base) + rng.uniform(-amount, amount, 3), 0.0, 1.0).tolist())


def pick(rng: np.random.Generator, palette: list[Color], amount: float = 0.06) -> Color:
    return jitter(rng, palette[int(rng.integers(len(palette)))], amount)


def shade(color: Color, factor: float) -> Color:
    return tuple(np.clip(np.asarray(color) * factor, 0.0, 1.0).tolist())


def box(lo, hi, color, color2=None, pattern=PLAIN, scale=4.0, shape="box") -> Part:
    return Part(shape, tuple(lo), tuple(hi), color, color2 or shade(color, 0.8), pattern, scale)


def _surface_pattern(rng: np.random.Generator) -> tuple[int, float]:
    pattern = int(rng.choice([PLAIN, STRIPES, CHECKER, NOISE, WOOD]))
    return pattern, float(rng.uniform(2.0, 10.0))


WHITES = [(0.92, 0.92, 0.9), (0.85, 0.86, 0.88), (0.95, 0.9, 0.8), (0.8, 0.84, 0.86)]
WOODS = [(0.55, 0.36, 0.2), (0.7, 0.5, 0.3), (0.4, 0.26, 0.16), (0.8, 0.65, 0.45)]
FABRICS = [
    (0.55, 0.2, 0.2),
    (0.2, 0.3, 0.55),
    (0.3, 0.45, 0.3),
    (0.6, 0.55, 0.45),
    (0.35, 0.35, 0.38),
    (0.65, 0.45, 0.2),
    (0.45, 0.25, 0.45),
]
METALS = [(0.75, 0.76, 0.78), (0.6, 0.62, 0.65), (0.3, 0.3, 0.32), (0.85, 0.85, 0.82)]
BRIGHTS = [(0.95, 0.85, 0.5), (0.9, 0.6, 0.3), (0.95, 0.95, 0.8), (0.6, 0.8, 0.95)]
GREENS = [(0.2, 0.5, 0.2), (0.3, 0.6, 0.25), (0.15, 0.4, 0.25), (0.4, 0.55, 0.2)]
POTS = [(0.7, 0.35, 0.2), (0.85, 0.85, 0.85), (0.25, 0.25, 0.3), (0.5, 0.4, 0.6)]
DARK = (0.05, 0.05, 0.07)


def toilet(rng: np.random.Generator) -> Template:
    c = pick(rng, WHITES)
    w, d = rng.uniform(0.38, 0.46), rng.uniform(0.62, 0.72)
    y0 = -d / 2
    return Template(
        (
            box((-w * 0.35, y0 + 0.2, 0), (w * 0.35, d / 2 - 0.05, 0.32), c),
            box((-w / 2, y0 + 0.18, 0.32), (w / 2, d / 2, 0.42), c, shape="cylinder"),
            box((-w * 0.45, y0 + 0.2, 0.41), (w * 0.45, d / 2 - 0.04, 0.44), shade(c, 0.85)),
            box((-w / 2, y0, 0.3), (w / 2, y0 + 0.2, 0.8), c),
        )
    )


def sink(rng: np.random.Generator) -> Template:
    cabinet = pick(rng, WOODS + WHITES)
    basin = pick(rng, WHITES)
    w, d = rng.uniform(0.6, 0.95), rng.uniform(0.5, 0.6)
    pattern, scale = _surface_pattern(rng)
    metal = pick(rng, METALS)
    return Template(
        (
            box((-w / 2, -d / 2, 0), (w / 2, d / 2, 0.82), cabinet, pattern=pattern, scale=scale),
            box((-w * 0.38, -d * 0.35, 0.82), (w * 0.38, d * 0.35, 0.9), basin, shape="cylinder"),
            box((-w * 0.3, -d * 0.27, 0.88), (w * 0.3, d * 0.27, 0.905), (0.45, 0.5, 0.55)),
            box((-0.03, -d / 2 + 0.02, 0.82), (0.03, -d / 2 + 0.08, 1.05), metal, shape="cylinder"),
            box((-0.03, -d / 2 + 0.05, 0.99), (0.03, -d * 0.1, 1.04), metal),
        )
    )


def bathtub(rng: np.random.Generator) -> Template:
    c = pick(rng, WHITES)
    w, d, h = rng.uniform(1.5, 1.75), rng.uniform(0.7, 0.8), rng.uniform(0.5, 0.6)
    water = jitter(rng, (0.55, 0.7, 0.8), 0.1)
    return Template(
        (
            box((-w / 2, -d / 2, 0), (w / 2, d / 2, h), c),
            box(
                (-w / 2 + 0.08, -d / 2 + 0.08, h - 0.01),
                (w / 2 - 0.08, d / 2 - 0.08, h + 0.005),
                water,
            ),
            box(
                (-w / 2 + 0.02, -0.04, h),
                (-w / 2 + 0.1, 0.04, h + 0.2),
                pick(rng, METALS),
                shape="cylinder",
            ),
        )
    )


def bed(rng: np.random.Generator) -> Template:
    frame = pick(rng, WOODS)
    w, d = rng.uniform(1.3, 1.8), rng.uniform(1.95, 2.1)
    sheet = pick(rng, WHITES)
    blanket = pick(rng, FABRICS)
    pattern, scale = _surface_pattern(rng)
    pillow = pick(rng, WHITES + FABRICS)
    head = rng.uniform(0.8, 1.15)
    parts = [
        box((-w / 2, -d / 2, 0), (w / 2, d / 2, 0.3), frame, pattern=WOOD, scale=6.0),
        box((-w / 2 + 0.03, -d / 2 + 0.05, 0.3), (w / 2 - 0.03, d / 2, 0.52), sheet),
        box(
            (-w / 2, -d / 2 + 0.6, 0.5),
            (w / 2, d / 2 + 0.01, 0.56),
            blanket,
            pattern=pattern,
            scale=scale,
        ),
        box((-w / 2, -d / 2 - 0.06, 0), (w / 2, -d / 2, head), frame, pattern=WOOD, scale=6.0),
    ]
    for x in (-w / 4, w / 4) if w > 1.4 else (0.0,):
        parts.append(box((x - 0.28, -d / 2 + 0.08, 0.52), (x + 0.28, -d / 2 + 0.45, 0.64), pillow))
    return Template(tuple(parts))


def lamp(rng: np.random.Generator, tall: bool = True) -> Template:
    metal = pick(rng, METALS)
    shade = pick(rng, BRIGHTS)
    height = rng.uniform(1.35, 1.7) if tall else rng.uniform(0.38, 0.5)
    radius = rng.uniform(0.18, 0.26) if tall else rng.uniform(0.11, 0.15)
    shade_h = radius * rng.uniform(1.0, 1.4)
    return Template(
        (
            box(
                (-radius * 0.7, -radius * 0.7, 0),
                (radius * 0.7, radius * 0.7, 0.04),
                metal,
                shape="cylinder",
            ),
            box((-0.02, -0.02, 0.04), (0.02, 0.02, height - shade_h), metal, shape="cylinder"),
            box(
                (-radius, -radius, height - shade_h),
                (radius, radius, height),
                shade,
                pattern=EMISSIVE,
                shape="cylinder",
            ),
        )
    )


def laptop(rng: np.random.Generator) -> Template:
    body = pick(rng, METALS)
    w, d = rng.uniform(0.3, 0.38), rng.uniform(0.22, 0.26)
    screen_h = d * rng.uniform(0.9, 1.0)
    glow = jitter(rng, (0.25, 0.45, 0.75), 0.15)
    return Template(
        (
            box((-w / 2, -d / 2, 0), (w / 2, d / 2, 0.02), body),
            box((-w / 2 + 0.03, -d / 2 + 0.04, 0.02), (w / 2 - 0.03, d * 0.1, 0.024), DARK),
            box((-w / 2, -d / 2, 0.02), (w / 2, -d / 2 + 0.015, 0.02 + screen_h), body),
            box(
                (-w / 2 + 0.015, -d / 2 + 0.015, 0.035),
                (w / 2 - 0.015, -d / 2 + 0.02, screen_h),
                glow,
                pattern=EMISSIVE,
            ),
        )
    )


def fridge(rng: np.random.Generator) -> Template:
    c = pick(rng, WHITES + METALS[:2])
    w, d, h = rng.uniform(0.65, 0.85), rng.uniform(0.65, 0.75), rng.uniform(1.7, 1.95)
    split = h * rng.uniform(0.55, 0.68)
    handle = pick(rng, METALS[2:])
    return Template(
        (
            box((-w / 2, -d / 2, 0), (w / 2, d / 2, h), c),
            box((-w / 2, d / 2, split - 0.01), (w / 2, d / 2 + 0.005, split + 0.01), DARK),
            box(
                (w / 2 - 0.1, d / 2, split + 0.1), (w / 2 - 0.07, d / 2 + 0.04, split + 0.5), handle
            ),
            box(
                (w / 2 - 0.1, d / 2, split - 0.4), (w / 2 - 0.07, d / 2 + 0.04, split - 0.1), handle
            ),
        )
    )


def microwave(rng: np.random.Generator) -> Template:
    c = pick(rng, WHITES + METALS)
    w, d, h = rng.uniform(0.45, 0.55), rng.uniform(0.33, 0.4), rng.uniform(0.27, 0.32)
    return Template(
        (
            box((-w / 2, -d / 2, 0), (w / 2, d / 2, h), c),
            box((-w / 2 + 0.03, d / 2, 0.04), (w / 2 - 0.14, d / 2 + 0.005, h - 0.04), DARK),
            box(
                (w / 2 - 0.12, d / 2, 0.04),
                (w / 2 - 0.03, d / 2 + 0.005, h - 0.04),
                shade(c, 0.6),
                pattern=STRIPES,
                scale=30.0,
            ),
        )
    )


def stove(rng: np.random.Generator) -> Template:
    c = pick(rng, WHITES + METALS)
    w, d = rng.uniform(0.58, 0.76), 0.6
    parts = [
        box((-w / 2, -d / 2, 0), (w / 2, d / 2, 0.88), c),
        box((-w / 2, -d / 2, 0.88), (w / 2, d / 2, 0.9), DARK),
        box((-w / 2 + 0.06, d / 2, 0.15), (w / 2 - 0.06, d / 2 + 0.005, 0.65), DARK),
        box((-w / 2 + 0.06, d / 2, 0.7), (w / 2 - 0.06, d / 2 + 0.01, 0.72), pick(rng, METALS)),
    ]
    for x in (-w / 4, w / 4):
        for y in (-d / 4, d / 4):
            parts.append(
                box(
                    (x - 0.09, y - 0.09, 0.9),
                    (x + 0.09, y + 0.09, 0.915),
                    (0.35, 0.35, 0.38),
                    shape="cylinder",
                )
            )
    return Template(tuple(parts))


def _seat(rng: np.random.Generator, width: float) -> Template:
    fabric = pick(rng, FABRICS)
    pattern, scale = _surface_pattern(rng)
    d = rng.uniform(0.8, 0.95)
    arm = 0.16
    back_h = rng.uniform(0.75, 0.9)
    legs = pick(rng, WOODS)
    cushion = shade(fabric, 1.15)
    return Template(
        (
            box((-width / 2, -d / 2, 0.0), (width / 2, d / 2, 0.1), legs),
            box(
                (-width / 2, -d / 2, 0.1),
                (width / 2, d / 2, 0.42),
                fabric,
                pattern=pattern,
                scale=scale,
            ),
            box((-width / 2 + arm, -d / 2 + 0.2, 0.42), (width / 2 - arm, d / 2, 0.5), cushion),
            box(
                (-width / 2, -d / 2, 0.42),
                (width / 2, -d / 2 + 0.2, back_h),
                fabric,
                pattern=pattern,
                scale=scale,
            ),
            box((-width / 2, -d / 2, 0.42), (-width / 2 + arm, d / 2, 0.62), fabric),
            box((width / 2 - arm, -d / 2, 0.42), (width / 2, d / 2, 0.62), fabric),
        )
    )


def sofa(rng: np.random.Generator) -> Template:
    return _seat(rng, rng.uniform(1.7, 2.3))


def armchair(rng: np.random.Generator) -> Template:
    return _seat(rng, rng.uniform(0.8, 0.95))


def television(rng: np.random.Generator) -> Template:
    frame = pick(rng, [DARK, (0.2, 0.2, 0.22), (0.6, 0.6, 0.62)])
    w = rng.uniform(0.9, 1.35)
    h = w * rng.uniform(0.56, 0.62)
    glow = jitter(rng, (0.2, 0.35, 0.6), 0.2)
    pattern = int(rng.choice([EMISSIVE, PLAIN]))
    return Template(
        (
            box((-0.15, -0.12, 0), (0.15, 0.12, 0.03), frame),
            box((-0.03, -0.03, 0.03), (0.03, 0.03, 0.1), frame),
            box((-w / 2, -0.03, 0.1), (w / 2, 0.03, 0.1 + h), frame),
            box(
                (-w / 2 + 0.03, 0.03, 0.13),
                (w / 2 - 0.03, 0.035, 0.07 + h),
                glow if pattern == EMISSIVE else DARK,
                pattern=pattern,
            ),
        )
    )


def plant(rng: np.random.Generator, small: bool = False) -> Template:
    pot = pick(rng, POTS)
    leaf = pick(rng, GREENS)
    scale = rng.uniform(0.35, 0.5) if small else rng.uniform(0.8, 1.2)
    r, pot_h = 0.16 * scale, 0.3 * scale
    crown = rng.uniform(0.25, 0.38) * scale
    top = pot_h + crown * 2 * rng.uniform(0.9, 1.6)
    parts = [
        box((-r, -r, 0), (r, r, pot_h), pot, shape="cylinder"),
        box(
            (-crown, -crown, pot_h * 0.8),
            (crown, crown, top),
            leaf,
            shade(leaf, 0.6),
            NOISE,
            14.0,
            shape="sphere",
        ),
    ]
    if not small and rng.random() < 0.6:
        side = crown * 0.7
        parts.append(
            box(
                (-side * 1.6, -side, top * 0.55),
                (side * 0.4, side, top * 0.95),
                shade(leaf, 0.85),
                leaf,
                NOISE,
                14.0,
                shape="sphere",
            )
        )
    return Template(tuple(parts))


def chair(rng: np.random.Generator) -> Template:
    wood = pick(rng, WOODS + METALS[2:])
    seat = pick(rng, FABRICS + WOODS)
    w = rng.uniform(0.42, 0.5)
    leg = 0.04
    parts = [box((-w / 2, -w / 2, 0.43), (w / 2, w / 2, 0.48), seat)]
    for x in (-w / 2, w / 2 - leg):
        for y in (-w / 2, w / 2 - leg):
            parts.append(box((x, y, 0), (x + leg, y + leg, 0.43), wood))
    parts.append(box((-w / 2, -w / 2, 0.48), (w / 2, -w / 2 + 0.05, rng.uniform(0.85, 1.0)), wood))
    return Template(tuple(parts))


def table(rng: np.random.Generator, width: float, depth: float, height: float) -> Template:
    wood = pick(rng, WOODS + WHITES)
    leg = 0.05
    parts = [
        box(
            (-width / 2, -depth / 2, height - 0.04),
            (width / 2, depth / 2, height),
            wood,
            pattern=WOOD,
            scale=5.0,
        )
    ]
    for x in (-width / 2 + 0.02, width / 2 - 0.02 - leg):
        for y in (-depth / 2 + 0.02, depth / 2 - 0.02 - leg):
            parts.append(box((x, y, 0), (x + leg, y + leg, height - 0.04), shade(wood, 0.8)))
    return Template(tuple(parts))


def cabinet(rng: np.random.Generator, width: float, depth: float, height: float) -> Template:
    """A closed block: counters, shelves, wardrobes, nightstands, TV stands, partitions."""
    c = pick(rng, WOODS + WHITES + FABRICS[4:5])
    pattern, scale = _surface_pattern(rng)
    top = shade(c, rng.uniform(0.6, 1.2))
    return Template(
        (
            box(
                (-width / 2, -depth / 2, 0),
                (width / 2, depth / 2, height - 0.03),
                c,
                pattern=pattern,
                scale=scale,
            ),
            box((-width / 2, -depth / 2, height - 0.03), (width / 2, depth / 2, height), top),
        )
    )


def shelf(rng: np.random.Generator, width: float, depth: float, height: float) -> Template:
    wood = pick(rng, WOODS + WHITES)
    books = pick(rng, FABRICS)
    return Template(
        (
            box(
                (-width / 2, -depth / 2, 0),
                (width / 2, depth / 2, height),
                wood,
                shade(books, 0.7),
                STRIPES,
                3.0 / max(height, 0.5),
            ),
        )
    )


TARGET_TEMPLATES: dict[str, Callable[[np.random.Generator], Template]] = {
    "toilet": toilet,
    "sink": sink,
    "bathtub": bathtub,
    "bed": bed,
    "lamp": lamp,
    "laptop": laptop,
    "fridge": fridge,
    "microwave": microwave,
    "stove": stove,
    "sofa": sofa,
    "television": television,
    "armchair": armchair,
    "plant": plant,
    "chair": chair,
}
