"""Environments over a scene bank: a batched one for rollouts and the gymnasium env and vector env.

``import activeview`` registers ``activeview/ActiveObjectDetection-v0`` (both entry points).
"""

from activeview import ENV_ID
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
from activeview.envs.vector import ActiveObjectDetectionVectorEnv

__all__ = [
    "DEFAULT_HORIZON",
    "DEFAULT_MAX_DEPTH",
    "ENV_ID",
    "ActiveObjectDetectionEnv",
    "ActiveObjectDetectionVectorEnv",
    "BatchedEnv",
    "Info",
    "Observation",
    "bank_splits",
    "episode_categories",
    "observation_space",
    "plan_split",
    "select_episodes",
]
