"""The gymnasium vector env of ``activeview/ActiveObjectDetection-v0``: N episodes, one BatchedEnv.

``gymnasium.make_vec(ENV_ID, num_envs=N, vectorization_mode="vector_entry_point", ...)`` builds
it. Episodes never terminate and all last ``horizon`` steps, so the N sub-environments start,
truncate and autoreset together: an autoreset is one batched reset of N freshly drawn episodes.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from activeview.data.bank import SceneBank
from activeview.envs.active_detection import env_bank
from activeview.envs.batched import (
    DEFAULT_HORIZON,
    DEFAULT_MAX_DEPTH,
    BatchedEnv,
    Info,
    Observation,
)
from activeview.envs.episodes import check_episode_ids

AUTORESET_MODES = (AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP)

Step = tuple[Observation, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]


class ActiveObjectDetectionVectorEnv(VectorEnv[Observation, np.ndarray, np.ndarray]):
    """``num_envs`` sub-environments of :class:`ActiveObjectDetectionEnv` over one scene bank.

    The arguments are the single env's (see its docstring; no ``render_mode``) plus
    ``num_envs`` and ``autoreset_mode``: ``NEXT_STEP`` (gymnasium's default: the step after
    the one that truncates returns the first observations of new episodes, reward 0, and
    ignores its actions) or ``SAME_STEP`` (the truncating step returns them, with the last
    observations and infos in ``info["final_obs"]`` and ``info["final_info"]``); the enum's
    value (``"SameStep"``) works too, as in a config file.

    ``reset(seed=s)`` seeds one generator from which every autoreset draws the N episodes
    (not one generator per sub-env, as SyncVectorEnv has); ``reset(options={"episode_id":
    ids})`` starts the bank's episodes ``ids`` (N,) instead. ``info`` is batched as in
    gymnasium's vector envs: each key holds an (N, ...) array, with its mask under ``_key``.
    """

    metadata = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(
        self,
        num_envs: int = 1,
        dataset: str | Path | None = None,
        *,
        bank: SceneBank | None = None,
        category: str | None = None,
        split: str | None = None,
        horizon: int = DEFAULT_HORIZON,
        max_depth: float = DEFAULT_MAX_DEPTH,
        images: bool = True,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
    ) -> None:
        if num_envs < 1:
            raise ValueError(f"num_envs must be at least 1, got {num_envs}")
        mode = AutoresetMode(autoreset_mode)
        if mode not in AUTORESET_MODES:
            raise ValueError(
                f"autoreset_mode {mode.value!r} is not supported: expected one of "
                f"{[m.value for m in AUTORESET_MODES]}"
            )
        bank, self._episode_ids = env_bank(dataset, bank, category, split, images)
        self._batch = BatchedEnv(bank, horizon=horizon, max_depth=max_depth, images=images)
        self.num_envs = num_envs
        self.metadata = {**self.metadata, "autoreset_mode": mode}
        self.single_observation_space = self._batch.single_observation_space
        self.single_action_space = self._batch.single_action_space
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self._ended = False  # NEXT_STEP: the last step truncated every episode

    @property
    def bank(self) -> SceneBank:
        """The scene bank the sub-environments step over."""
        return self._batch.bank

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Observation, dict[str, Any]]:
        super().reset(seed=seed)
        return self._start(options)

    def step(self, actions: np.ndarray) -> Step:
        if self._ended:
            obs, info = self._start(None)
            no = np.zeros(self.num_envs, dtype=bool)
            return obs, np.zeros(self.num_envs, dtype=np.float32), no, no.copy(), info
        obs, reward, terminated, truncated, info = self._batch.step(actions)
        info = self._masked(info)
        if not truncated.any():  # the batch truncates together
            return obs, reward, terminated, truncated, info
        if self.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP:
            self._ended = True
            return obs, reward, terminated, truncated, info
        final_obs = np.empty(self.num_envs, dtype=object)
        final_obs[:] = [{key: value[i] for key, value in obs.items()} for i in range(self.num_envs)]
        final = {"final_obs": final_obs, "final_info": info}
        obs, reset_info = self._start(None)
        masks = {f"_{key}": self._every() for key in final}
        return obs, reward, terminated, truncated, {**reset_info, **final, **masks}

    def _start(self, options: dict[str, Any] | None) -> tuple[Observation, dict[str, Any]]:
        if options is not None and "episode_id" in options:
            ids = check_episode_ids(options["episode_id"], self._episode_ids)
            if ids.shape != (self.num_envs,):
                raise ValueError(
                    f"options['episode_id'] must hold {self.num_envs} episode ids, one per "
                    f"sub-env, got shape {ids.shape}"
                )
        else:
            ids = self._episode_ids[
                self.np_random.integers(self._episode_ids.size, size=self.num_envs)
            ]
        self._ended = False
        obs, info = self._batch.reset(ids)
        return obs, self._masked(info)

    def _masked(self, info: Info) -> dict[str, Any]:
        return {**info, **{f"_{key}": self._every() for key in info}}

    def _every(self) -> np.ndarray:
        # Every info key is present for every sub-env; wrappers may update masks in place.
        return np.ones(self.num_envs, dtype=bool)
