"""Many episodes stepped at once by indexing a scene bank: the one code path behind every env.

A step of B episodes is a gather of B rows of the bank's transition table followed by gathers of
the rewards, detector outcomes and (optionally) views at the reached poses.
"""

from __future__ import annotations

import numpy as np
from gymnasium import spaces

from activeview.data.bank import SceneBank
from activeview.utils.errors import ConfigError
from activeview.world.catalog import ACTION_NAMES, N_ACTIONS

Observation = dict[str, np.ndarray]
Info = dict[str, np.ndarray]

DEFAULT_HORIZON = 10
DEFAULT_MAX_DEPTH = 10.0  # metres; farther depth readings are clipped to it

VALID_ACTIONS = (
    f"expected an integer in [0, {N_ACTIONS - 1}] ("
    + ", ".join(f"{index}={name}" for index, name in enumerate(ACTION_NAMES))
    + ")"
)


# What the robot knows of its target: the detector's box and score (zeros when not detected)
# and the selected object's visible box in the view (the paper's b-hat; zeros when out of view).
TARGET_FIELDS = ("x0", "y0", "x1", "y1", "score", "view_x0", "view_y0", "view_x1", "view_y1")


def target_observation(bank: SceneBank, pose: np.ndarray, slot: np.ndarray) -> np.ndarray:
    """(..., 9) float32 :data:`TARGET_FIELDS` of the targets ``slot`` at poses ``pose``."""
    score = bank.reward[pose, slot][..., None]
    return np.concatenate([bank.target_box[pose, slot], score, bank.gt_box[pose, slot]], axis=-1)


def observation_space(bank: SceneBank, max_depth: float, images: bool) -> spaces.Dict:
    """Space of one episode's observation; without images only the target's boxes are kept."""
    target = spaces.Box(0.0, 1.0, shape=(len(TARGET_FIELDS),), dtype=np.float32)
    if not images:
        return spaces.Dict({"target": target})
    height, width = bank.image_size
    depth_height, depth_width = bank.depth_size
    return spaces.Dict(
        {
            "rgb": spaces.Box(0, 255, shape=(height, width, 3), dtype=np.uint8),
            "depth": spaces.Box(
                0.0, max_depth, shape=(depth_height, depth_width, 1), dtype=np.float32
            ),
            "target": target,
        }
    )


def check_actions(actions: np.ndarray, batch_size: int) -> np.ndarray:
    """The actions as an integer array of shape (batch_size,), or a one-line ValueError."""
    actions = np.asarray(actions)
    if actions.shape != (batch_size,):
        raise ValueError(
            f"expected {batch_size} actions, one per episode, got shape {actions.shape}"
        )
    if not np.issubdtype(actions.dtype, np.integer):
        raise ValueError(f"invalid actions of dtype {actions.dtype}: {VALID_ACTIONS}")
    invalid = actions[(actions < 0) | (actions >= N_ACTIONS)]
    if invalid.size:
        raise ValueError(f"invalid action {invalid[0]}: {VALID_ACTIONS}")
    return actions


class BatchedEnv:
    """Steps a batch of episodes of one scene bank in lock-step.

    Observations are dicts of stacked arrays (``rgb (B,H,W,3) uint8``, ``depth (B,H,W,1)``
    float32 metres clipped to ``max_depth``, ``target (B,9)`` = :data:`TARGET_FIELDS`).
    The reward of a step is the reward at the pose it reaches.
    There is no autoreset: a batch starts together, never terminates and truncates together
    after ``horizon`` steps, which is what evaluation and online rollouts need (the gymnasium
    vector env :class:`~activeview.envs.vector.ActiveObjectDetectionVectorEnv` adds autoreset).
    ``images=False`` skips gathering views (``target`` only).
    """

    def __init__(
        self,
        bank: SceneBank,
        horizon: int = DEFAULT_HORIZON,
        max_depth: float = DEFAULT_MAX_DEPTH,
        images: bool = True,
    ) -> None:
        if horizon < 1:
            raise ConfigError(f"horizon must be at least 1 step, got {horizon}")
        if images and not bank.has_images:
            raise ValueError(
                "this scene bank was loaded without images: load it with images=True "
                "or build the env with images=False"
            )
        self.bank = bank
        self.horizon = horizon
        self.max_depth = max_depth
        self.images = images
        self.single_observation_space = observation_space(bank, max_depth, images)
        self.single_action_space = spaces.Discrete(N_ACTIONS)
        self.episode = np.zeros(0, dtype=np.int64)
        self.pose = np.zeros(0, dtype=np.int64)
        self.slot = np.zeros(0, dtype=np.int64)
        self.t = horizon  # no running episodes until the first reset

    @property
    def batch_size(self) -> int:
        return int(self.pose.shape[0])

    def reset(self, episode_ids: np.ndarray) -> tuple[Observation, Info]:
        """Start the bank's episodes ``episode_ids`` (indices into ``bank.episodes``)."""
        ids = np.asarray(episode_ids)
        n_episodes = len(self.bank.episodes)
        if ids.ndim != 1 or ids.size == 0 or not np.issubdtype(ids.dtype, np.integer):
            raise ValueError(f"expected a non-empty 1-D array of episode ids, got {ids!r}")
        if ids.min() < 0 or ids.max() >= n_episodes:
            raise ValueError(
                f"episode ids must lie in [0, {n_episodes}), got {ids.min()}..{ids.max()}"
            )
        self.episode = ids.astype(np.int64)
        self.pose = self.bank.episodes.pose[self.episode].astype(np.int64)
        self.slot = self.bank.episodes.slot[self.episode].astype(np.int64)
        self.t = 0
        return self._observe(), self._info()

    def step(
        self, actions: np.ndarray
    ) -> tuple[Observation, np.ndarray, np.ndarray, np.ndarray, Info]:
        """Apply one action per episode; returns obs, reward, terminated, truncated, info."""
        if self.t >= self.horizon:
            raise RuntimeError(
                f"no running episodes (they truncate after {self.horizon} steps): call reset()"
            )
        actions = check_actions(actions, self.batch_size)
        self.pose = self.bank.next_pose[self.pose, actions].astype(np.int64)
        self.t += 1
        reward = self.bank.reward[self.pose, self.slot]
        terminated = np.zeros(self.batch_size, dtype=bool)
        truncated = np.full(self.batch_size, self.t == self.horizon)
        return self._observe(), reward, terminated, truncated, self._info()

    def _observe(self) -> Observation:
        bank, pose = self.bank, self.pose
        obs = {"target": target_observation(bank, pose, self.slot)}
        if self.images:
            depth = np.clip(bank.depth[pose], 0.0, self.max_depth, dtype=np.float32)
            obs["rgb"] = bank.rgb[pose]
            obs["depth"] = depth[..., None]
        return obs

    def _info(self) -> Info:
        bank, pose = self.bank, self.pose
        matched = bank.matched_detections[pose, self.slot]
        return {
            "episode_id": self.episode.copy(),
            "pose": pose.copy(),
            "cell": bank.pose_cell[pose],
            "heading": bank.pose_heading[pose],
            "position": bank.pose_xy[pose],
            "slot": self.slot.copy(),
            "score": bank.reward[pose, self.slot],
            "hit": matched > 0,
            "matched_detections": matched,
            "class_detections": bank.class_detections[pose, bank.target_class(pose, self.slot)],
        }
