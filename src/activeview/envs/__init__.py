"""Environments over a scene bank: a batched one for rollouts and the gymnasium wrapper.

Importing this package registers ``activeview/ActiveObjectDetection-v0`` with gymnasium.
"""

import gymnasium

from activeview.envs.active_detection import ActiveObjectDetectionEnv
from activeview.envs.batched import (
    DEFAULT_HORIZON,
    DEFAULT_MAX_DEPTH,
    BatchedEnv,
    Info,
    Observation,
    observation_space,
)
from activeview.envs.episodes import bank_splits, episode_categories, plan_split, select_episodes

ENV_ID = "activeview/ActiveObjectDetection-v0"

gymnasium.register(
    id=ENV_ID, entry_point="activeview.envs.active_detection:ActiveObjectDetectionEnv"
)

__all__ = [
    "DEFAULT_HORIZON",
    "DEFAULT_MAX_DEPTH",
    "ENV_ID",
    "ActiveObjectDetectionEnv",
    "BatchedEnv",
    "Info",
    "Observation",
    "bank_splits",
    "episode_categories",
    "observation_space",
    "plan_split",
    "select_episodes",
]
