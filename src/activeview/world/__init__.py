"""The embedded procedural world: floor plans, the pose grid and the renderer.

Nothing here knows of detectors, datasets or policies: :mod:`activeview.data` renders a world
config into an interactive dataset.
"""

from activeview.world.catalog import (
    ACTION_NAMES,
    CATEGORIES,
    N_ACTIONS,
    OBJECT_CLASSES,
    Action,
    category_index,
)
from activeview.world.config import GENERATOR_VERSION, SPLITS, WorldConfig, load_world_config

__all__ = [
    "ACTION_NAMES",
    "CATEGORIES",
    "GENERATOR_VERSION",
    "N_ACTIONS",
    "OBJECT_CLASSES",
    "SPLITS",
    "Action",
    "WorldConfig",
    "category_index",
    "load_world_config",
]
