"""Room categories, object classes and the robot's actions: the vocabulary every module shares."""

from __future__ import annotations

from enum import IntEnum

from activeview.utils.errors import ConfigError

CATEGORIES: tuple[str, ...] = ("bathroom", "bedroom", "kitchen", "living_room")

# Detectable classes. A class's index is its detector label; never reorder, only append.
OBJECT_CLASSES: tuple[str, ...] = (
    "toilet",
    "sink",
    "bathtub",
    "bed",
    "lamp",
    "laptop",
    "fridge",
    "microwave",
    "stove",
    "sofa",
    "television",
    "armchair",
    "plant",
    "chair",
)

# Which target classes a category's floor plans contain, and how many of each at most.
CATEGORY_TARGETS: dict[str, dict[str, int]] = {
    "bathroom": {"toilet": 1, "sink": 2, "bathtub": 1, "plant": 1, "lamp": 1},
    "bedroom": {"bed": 1, "lamp": 2, "laptop": 1, "plant": 1, "television": 1, "chair": 1},
    "kitchen": {"fridge": 1, "microwave": 1, "stove": 1, "sink": 1, "plant": 1, "chair": 2},
    "living_room": {
        "sofa": 1,
        "television": 1,
        "armchair": 2,
        "lamp": 1,
        "plant": 2,
        "laptop": 1,
    },
}


class Action(IntEnum):
    """The paper's seven discrete actions, in its order."""

    MOVE_AHEAD = 0
    MOVE_BACK = 1
    MOVE_LEFT = 2
    MOVE_RIGHT = 3
    ROTATE_LEFT = 4
    ROTATE_RIGHT = 5
    STOP = 6


ACTION_NAMES: tuple[str, ...] = (
    "MoveAhead",
    "MoveBack",
    "MoveLeft",
    "MoveRight",
    "RotateLeft",
    "RotateRight",
    "Stop",
)
N_ACTIONS = len(ACTION_NAMES)


def category_index(name: str) -> int:
    """Index of a room category; a clear error names the valid ones."""
    if name not in CATEGORIES:
        raise ConfigError(f"unknown category {name!r}: expected one of {', '.join(CATEGORIES)}")
    return CATEGORIES.index(name)
