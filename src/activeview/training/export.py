"""The offline buffer as a Minari dataset, the offline-RL ecosystem's format (``minari`` extra).

The behaviour policy's episodes are collected as the DT's offline buffer is
(:func:`~activeview.training.collect.collect_trajectories` over the training plans), then
replayed through the batched env to record what an agent observes. The dataset carries the
env spec, so ``minari.load_dataset(id).recover_environment()`` rebuilds the env it came from
(``eval_env=True``: the same env on the test plans), and each episode's ``options`` hold its
``episode_id``, which ``env.reset(options=...)`` takes to start that episode again.
"""

from __future__ import annotations

import dataclasses
import os
import shutil
import warnings
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import gymnasium as gym
import numpy as np

from activeview import ENV_ID
from activeview.envs.batched import DEFAULT_HORIZON, DEFAULT_MAX_DEPTH, BatchedEnv
from activeview.envs.episodes import select_episodes
from activeview.training.buffer import Trajectories
from activeview.training.collect import collect_trajectories
from activeview.utils.environment import environment_variable
from activeview.utils.errors import UserError

if TYPE_CHECKING:
    from minari.data_collector import EpisodeBuffer

MINARI_ROOT_VARIABLE = "MINARI_DATASETS_PATH"


@dataclass(frozen=True)
class MinariExport:
    """Where an export went and what it holds."""

    dataset_id: str
    path: Path
    episodes: int
    steps: int
    mean_return: float


def minari_root(out: Path | None) -> Path:
    """``out``, else ``$MINARI_DATASETS_PATH``, else Minari's default ``~/.minari/datasets``."""
    if out is not None:
        return Path(out)
    return Path(os.environ.get(MINARI_ROOT_VARIABLE, Path.home() / ".minari" / "datasets"))


def export_minari(
    dataset: Path,
    out: Path | None,
    policy: str,
    episodes: int,
    seed: int,
    dataset_id: str | None = None,
    category: str | None = None,
    horizon: int = DEFAULT_HORIZON,
    images: bool = True,
    chunk: int = 256,
) -> MinariExport:
    """Write ``episodes`` rollouts of ``policy`` on the training plans of ``dataset`` (one
    room ``category`` or all) as the Minari dataset ``dataset_id`` under the root
    :func:`minari_root` of ``out``; ``images=False`` keeps the ``target`` observation only.

    The default id is ``activeview/<dataset directory>-<policy>-v0``. An existing dataset is
    never overwritten, and a failed export removes what it wrote.
    """
    minari = _import_minari()
    dataset = Path(dataset).resolve()
    dataset_id = dataset_id or f"activeview/{dataset.name}-{policy}-v0"
    try:
        minari.dataset.minari_dataset.parse_dataset_id(dataset_id)
    except ValueError as error:
        raise UserError(f"--dataset-id {dataset_id!r}: {error}") from None
    root = minari_root(out)
    path = root / dataset_id
    if path.exists():
        raise UserError(
            f"the Minari dataset {dataset_id} already exists at {path}: pass another "
            "--dataset-id or delete it"
        )
    env = gym.make(
        ENV_ID,
        dataset=str(dataset),
        category=category,
        split="train",
        horizon=horizon,
        images=images,
    )
    bank = env.unwrapped.bank
    pool = select_episodes(bank, None if category is None else [category], "train")
    trajectories = collect_trajectories(
        bank, policy, pool, episodes, horizon, seed, cache_dir=None, dataset_key=str(dataset)
    )
    eval_spec = dataclasses.replace(env.spec, kwargs={**env.spec.kwargs, "split": "test"})
    replay = BatchedEnv(bank, horizon=horizon, max_depth=DEFAULT_MAX_DEPTH, images=images)
    buffers = _episode_buffers(replay, trajectories, chunk)
    # Minari reads its root from there only.
    with environment_variable(MINARI_ROOT_VARIABLE, str(root)):
        try:
            with warnings.catch_warnings():
                # Minari asks for an author, e-mail and code link, which an export cannot know.
                warnings.filterwarnings("ignore", message=".*is set to None", category=UserWarning)
                written = minari.create_dataset_from_buffers(
                    dataset_id,
                    next(buffers),
                    env=env,
                    eval_env=eval_spec,
                    algorithm_name=f"activeview-{policy}",
                    description=(
                        f"{episodes} episodes of the {policy} policy on the training plans "
                        f"of {dataset} ({category or 'all categories'}), horizon {horizon}, "
                        f"seed {seed}"
                        + ("" if images else ", without images")
                    ),
                    jpeg_encoding=False,  # lossless: the views are the env's observations
                )
                for buffer in buffers:
                    written.update_dataset_from_buffer(buffer)
        except BaseException:
            shutil.rmtree(path, ignore_errors=True)
            raise
    return MinariExport(
        dataset_id=dataset_id,
        path=path,
        episodes=len(trajectories),
        steps=len(trajectories) * horizon,
        mean_return=float(trajectories.returns.mean()),
    )


def _episode_buffers(
    env: BatchedEnv, trajectories: Trajectories, chunk: int
) -> Iterator[list[EpisodeBuffer]]:
    """Minari episode buffers of ``trajectories``, replayed ``chunk`` episodes at a time."""
    from minari.data_collector import EpisodeBuffer

    for start in range(0, len(trajectories), chunk):
        part = trajectories.take(slice(start, start + chunk))
        obs, info = env.reset(part.episode)
        observations, infos = [obs], [info]
        for t in range(part.horizon):
            obs, reward, _, _, info = env.step(part.action[:, t])
            if not np.array_equal(reward, part.reward[:, t]):
                raise RuntimeError("the replayed rewards differ from the collected ones")
            observations.append(obs)
            infos.append(info)
        obs_steps = {key: np.stack([o[key] for o in observations], axis=1) for key in obs}
        info_steps = {key: np.stack([i[key] for i in infos], axis=1) for key in info}
        not_done = np.zeros(part.horizon, dtype=bool)
        yield [
            EpisodeBuffer(
                id=start + i,
                options={"episode_id": int(part.episode[i])},
                observations={key: value[i] for key, value in obs_steps.items()},
                actions=part.action[i],
                rewards=part.reward[i],
                terminations=not_done,
                truncations=np.arange(1, part.horizon + 1) == part.horizon,
                infos={key: value[i] for key, value in info_steps.items()},
            )
            for i in range(len(part))
        ]


def _import_minari():
    try:
        import minari
    except ImportError:
        raise UserError(
            "Minari export needs the minari package: pip install 'activeview[minari]'"
        ) from None
    return minari
