"""The gymnasium environment ``activeview/ActiveObjectDetection-v0``: one episode at a time.

It is a thin wrapper over :class:`BatchedEnv` with a batch of one, so the single, vector and
batched environments share every line of transition, reward and observation code.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from activeview.data.bank import SceneBank
from activeview.envs.batched import (
    DEFAULT_HORIZON,
    DEFAULT_MAX_DEPTH,
    VALID_ACTIONS,
    BatchedEnv,
    Info,
    Observation,
)
from activeview.envs.episodes import check_episode_ids, select_episodes, stored_split


class ActiveObjectDetectionEnv(gym.Env[Observation, np.int64]):
    """
    ## Description

    A robot moves over a pre-rendered floor plan so that a frozen object detector sees its
    target object well (active object detection, "Learning to View", Ding et al.). Every pose
    of the plan's grid was rendered and run through the detector when the dataset was built
    (``activeview dataset build``), so a step is a lookup in the scene bank.

    ## Action Space

    ``Discrete(7)``, in the order of ``activeview.world.catalog.Action``:

    - 0: MoveAhead, 1: MoveBack, 2: MoveLeft, 3: MoveRight (one grid cell; blocked moves keep
      the pose)
    - 4: RotateLeft, 5: RotateRight (one heading step)
    - 6: Stop (keeps the pose; the episode goes on)

    ## Observation Space

    A ``Dict``; ``images=False`` keeps ``target`` only.

    | Key      | Shape       | Dtype   | Min | Max         | Description                           |
    |----------|-------------|---------|-----|-------------|---------------------------------------|
    | `rgb`    | `(H, W, 3)` | uint8   | 0   | 255         | the view at the current pose          |
    | `depth`  | `(H, W, 1)` | float32 | 0   | `max_depth` | metres, clipped to `max_depth`        |
    | `target` | `(9,)`      | float32 | 0   | 1           | `TARGET_FIELDS`, see below            |

    ``target`` is the detector's normalised box of the target (``x0, y0, x1, y1``) and its
    ``score``, zeros when the target is not detected, then the target's visible ground-truth
    box in the view (``view_x0 .. view_y1``, the paper's b-hat), zeros when out of view.

    ## Rewards

    The detection score of the target at the pose reached: the confidence of the detector's
    best detection of the target's class whose IoU with the target's box is at least 0.5, else
    0. A reward lies in [0, 1], an episode's return in [0, ``horizon``].

    ## Starting State

    One of the bank's initial episodes (a start pose and a target object the detector barely
    sees) in ``category`` and ``split``, drawn uniformly with ``self.np_random``;
    ``reset(options={"episode_id": i})`` starts the bank's episode ``i`` instead.

    ## Episode End

    Episodes never terminate; they truncate after ``horizon`` steps (10 by default, the paper's T).

    ## Info

    ``episode_id`` (index into the bank's episodes), ``pose`` (global pose index), ``cell``,
    ``heading``, ``position`` (metres), target ``slot``, and at the current pose the target's
    ``score``, ``hit`` (a confident detection matches it), ``matched_detections`` and
    ``class_detections``. No key collides with gymnasium's wrappers (``RecordEpisodeStatistics``
    adds ``episode``).

    ## Arguments

    ```python
    import gymnasium as gym, activeview
    env = gym.make("activeview/ActiveObjectDetection-v0", dataset="data/quickstart",
                   category="kitchen", split="test")
    ```

    | Parameter     | Type              | Default | Description                                    |
    |---------------|-------------------|---------|------------------------------------------------|
    | `dataset`     | str or Path       | `None`  | dataset directory (`activeview dataset build`) |
    | `bank`        | SceneBank         | `None`  | an already loaded bank instead of `dataset`    |
    | `category`    | str               | `None`  | room category of the episodes; `None` = all    |
    | `split`       | str               | `None`  | an evaluation split (`train-heldout` too)      |
    | `horizon`     | int               | 10      | steps per episode                              |
    | `max_depth`   | float             | 10.0    | metres at which depth is clipped               |
    | `images`      | bool              | `True`  | observe `rgb` and `depth` (else `target` only) |
    | `render_mode` | str               | `None`  | `"rgb_array"`: the view at the current pose    |

    ## Vectorized environment

    ``gym.make_vec(..., num_envs=N, vectorization_mode="vector_entry_point")`` returns an
    :class:`~activeview.envs.vector.ActiveObjectDetectionVectorEnv`: N episodes of one scene
    bank stepped by array indexing, with autoreset.

    ## Version History

    * v0: Initial version. The bank's episode index in ``info`` and in ``reset`` options is
      ``episode_id`` (it was ``episode``, which clashed with ``RecordEpisodeStatistics``).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 4}

    def __init__(
        self,
        dataset: str | Path | None = None,
        *,
        bank: SceneBank | None = None,
        category: str | None = None,
        split: str | None = None,
        horizon: int = DEFAULT_HORIZON,
        max_depth: float = DEFAULT_MAX_DEPTH,
        images: bool = True,
        render_mode: str | None = None,
    ) -> None:
        bank, self._episode_ids = env_bank(dataset, bank, category, split, images)
        # Rendering shows the stored view, so it needs a bank with images (not image observations).
        self.metadata = {**self.metadata, "render_modes": ["rgb_array"] if bank.has_images else []}
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(
                f"render_mode {render_mode!r} is not available: expected one of "
                f"{[None, *self.metadata['render_modes']]}"
            )
        self._batch = BatchedEnv(bank, horizon=horizon, max_depth=max_depth, images=images)
        self.observation_space = self._batch.single_observation_space
        self.action_space = self._batch.single_action_space
        self.render_mode = render_mode

    @property
    def bank(self) -> SceneBank:
        """The scene bank the env steps over."""
        return self._batch.bank

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Observation, dict[str, Any]]:
        super().reset(seed=seed)
        obs, info = self._batch.reset(np.array([self._choose_episode(options)]))
        return _first_obs(obs), _first_info(info)

    def step(self, action: np.int64) -> tuple[Observation, float, bool, bool, dict[str, Any]]:
        if not self.action_space.contains(action):
            raise ValueError(f"invalid action {action!r}: {VALID_ACTIONS}")
        obs, reward, terminated, truncated, info = self._batch.step(np.array([action]))
        return (
            _first_obs(obs),
            float(reward[0]),
            bool(terminated[0]),
            bool(truncated[0]),
            _first_info(info),
        )

    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            return None
        return self._batch.bank.rgb[self._batch.pose[0]].copy()

    def _choose_episode(self, options: dict[str, Any] | None) -> int:
        if options is None or "episode_id" not in options:
            return int(self._episode_ids[self.np_random.integers(self._episode_ids.size)])
        return int(check_episode_ids(np.array([options["episode_id"]]), self._episode_ids)[0])


def env_bank(
    dataset: str | Path | None,
    bank: SceneBank | None,
    category: str | None,
    split: str | None,
    images: bool,
) -> tuple[SceneBank, np.ndarray]:
    """The bank an env steps over (``bank``, or ``dataset`` loaded) and its selected episode ids."""
    if (dataset is None) == (bank is None):
        raise ValueError("pass exactly one of dataset= (a directory) or bank= (a SceneBank)")
    categories = None if category is None else [category]
    if bank is None:
        # Imported here so that building an env from a bank never touches the dataset reader.
        from activeview.data import load_bank

        splits = None if split is None else [stored_split(split)]
        bank = load_bank(dataset, categories=categories, splits=splits, images=images)
    return bank, select_episodes(bank, categories, split)


def _first_obs(obs: Observation) -> Observation:
    return {key: value[0] for key, value in obs.items()}


def _first_info(info: Info) -> dict[str, Any]:
    return {key: value[0].tolist() for key, value in info.items()}
