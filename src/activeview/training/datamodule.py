"""The Lightning data side of DT training: a trajectory buffer sampled into context windows.

``setup`` loads the dataset's scene bank once and fills the buffer with a behaviour policy's
rollouts (Algorithm 1, stage 1). Each training epoch draws ``steps_per_epoch`` batches from the
buffer's contents at that moment, so online rollouts added between epochs (stage 2) are trained
on. Validation yields batches of fixed val episode ids, which the LightningModule rolls out.
"""

from __future__ import annotations

import functools
import logging
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import lightning as L
import numpy as np
import torch
from torch.utils.data import DataLoader, Dataset, IterableDataset

from activeview.data.bank import SceneBank
from activeview.data.features import cached_name
from activeview.data.loader import load_bank
from activeview.data.storage import read_manifest
from activeview.envs.episodes import (
    DEFAULT_HELDOUT_FRACTION,
    HELDOUT_SPLIT,
    check_heldout_fraction,
    episode_ids,
    select_episodes,
)
from activeview.evaluation.diagnostics import OracleValues
from activeview.evaluation.evaluate import sample_episodes
from activeview.policies import POLICIES
from activeview.training.buffer import (
    SAMPLERS,
    Trajectories,
    TrajectoryBuffer,
    trajectory_weights,
)
from activeview.training.collect import collect_trajectories
from activeview.training.windows import (
    IMAGE_KEYS,
    OBSERVATION_KEYS,
    check_observation_keys,
    check_window_starts,
    gather_batch,
    gather_episodes,
    gather_transitions,
    sample_windows,
)
from activeview.utils.config import stable_hash
from activeview.world.catalog import category_index

logger = logging.getLogger(__name__)

TOP_WITHIN = ("buffer", "plan")  # data.top_within: what the top sampler ranks returns within

# What a training batch holds: context windows (the DT), single transitions (Q-learning and SAC)
# or whole episodes (REINFORCE). The model chooses; fit links data.batch_kind to it.


@dataclass(frozen=True)
class WindowSpec:
    """How training windows are drawn and gathered (the ``data.*`` keys of the same names)."""

    sampler: str
    variance_floor: float
    return_temperature: float
    top_fraction: float
    top_within: str
    batch_size: int
    context: int
    window_starts: str
    keys: tuple[str, ...]
    max_depth: float

    def weights(self, trajectories: Trajectories, pose_plan: np.ndarray) -> np.ndarray:
        """(N,) probabilities of drawing each of ``trajectories`` (:func:`trajectory_weights`);
        ``pose_plan`` (the bank's) gives each start's floor plan for ``top_within: plan``."""
        plans = pose_plan[trajectories.pose[:, 0]] if self.top_within == "plan" else None
        return trajectory_weights(
            trajectories.reward,
            self.sampler,
            self.variance_floor,
            self.return_temperature,
            self.top_fraction,
            plans,
        )


class WindowStream(IterableDataset):
    """``steps`` batches of windows per pass, drawn from a buffer's current contents.

    Each pass (epoch) seeds its generator from ``(seed, rank, epoch)`` given by ``position``, so
    ranks draw different windows and a resumed epoch draws the same ones. Sampling weights are
    recomputed whenever the buffer's contents change, even within a pass.
    """

    def __init__(
        self,
        bank: SceneBank,
        buffer: TrajectoryBuffer,
        steps: int,
        spec: WindowSpec,
        seed: int,
        position: Callable[[], tuple[int, int]],
        teacher: OracleValues | None = None,
    ) -> None:
        self.bank = bank
        self.teacher = teacher
        self.buffer = buffer
        self.steps = steps
        self.spec = spec
        self.seed = seed
        self.position = position

    def __len__(self) -> int:
        return self.steps

    def __iter__(self) -> Iterator[dict[str, torch.Tensor]]:
        rank, epoch = self.position()
        rng = np.random.default_rng(np.random.SeedSequence(self.seed, spawn_key=(rank, epoch)))
        weighed, weights = None, None
        for _ in range(self.steps):
            trajectories = self.buffer.trajectories
            if trajectories is not weighed:
                spec = self.spec
                weights = spec.weights(trajectories, self.bank.pose_plan)
                weighed = trajectories
            yield self.draw(rng, trajectories, weights)

    def draw(
        self, rng: np.random.Generator, trajectories: Trajectories, weights: np.ndarray
    ) -> dict[str, torch.Tensor]:
        """One batch from ``trajectories`` (the buffer's contents) drawn with sampling
        ``weights``; with a teacher, ``rollout`` (B,) bool marks the windows of the student's
        own rollouts."""
        spec = self.spec
        traj, start = sample_windows(
            rng, weights, spec.batch_size, spec.context, trajectories.horizon, spec.window_starts
        )
        batch = gather_batch(
            self.bank,
            trajectories,
            traj,
            start,
            spec.context,
            spec.keys,
            spec.max_depth,
            self.teacher,
        )
        if self.teacher is not None:
            batch["rollout"] = torch.from_numpy(self.buffer.collected_online()[traj])
        return batch


class TransitionStream(WindowStream):
    """Single steps with their next observation, for Q-learning and SAC: trajectories drawn as
    for windows (``spec.sampler``, with replacement), then a step uniform in ``[0, T)``."""

    def draw(
        self, rng: np.random.Generator, trajectories: Trajectories, weights: np.ndarray
    ) -> dict[str, torch.Tensor]:
        spec = self.spec
        traj = rng.choice(len(weights), size=spec.batch_size, p=weights).astype(np.int64)
        step = rng.integers(0, trajectories.horizon, size=spec.batch_size, dtype=np.int64)
        return gather_transitions(self.bank, trajectories, traj, step, spec.keys, spec.max_depth)


class EpisodeStream(WindowStream):
    """Whole trajectories with their rewards, for REINFORCE, drawn as for windows."""

    def draw(
        self, rng: np.random.Generator, trajectories: Trajectories, weights: np.ndarray
    ) -> dict[str, torch.Tensor]:
        spec = self.spec
        traj = rng.choice(len(weights), size=spec.batch_size, p=weights).astype(np.int64)
        return gather_episodes(self.bank, trajectories, traj, spec.keys, spec.max_depth)


def behaviour_counts(shares: Sequence[float], n: int) -> list[int]:
    """Trajectories per behaviour: ``n`` split by ``shares`` (largest remainders), summing to n."""
    exact = np.asarray(shares, dtype=np.float64) * n
    counts = np.floor(exact).astype(np.int64)
    counts[np.argsort(counts - exact, kind="stable")[: n - counts.sum()]] += 1
    return counts.tolist()


# Privileged teachers of data.teacher (beyond the paper): labels for every buffer state.
TEACHERS = ("oracle",)

STREAMS = {"windows": WindowStream, "transitions": TransitionStream, "episodes": EpisodeStream}


class EpisodeIds(Dataset):
    """Map-style dataset of episode ids; batches collate to LongTensors."""

    def __init__(self, ids: np.ndarray) -> None:
        self.ids = ids

    def __len__(self) -> int:
        return int(self.ids.shape[0])

    def __getitem__(self, index: int) -> int:
        return int(self.ids[index])


class TrajectoryDataModule(L.LightningDataModule):
    """Offline buffer, training windows and validation episodes of one interactive dataset.

    Args:
        dataset: dataset directory (built by ``activeview dataset build``). Default
            ``"data/quickstart"``.
        categories: room categories to train and validate on; ``None`` (default) = all the
            dataset's.
        behaviour: policy filling the offline buffer, ``random``, ``expert`` (default) or
            ``oracle``; or, beyond the paper, a mixture ``{name: share}`` (e.g. ``{oracle: 0.5,
            expert: 0.5}``): each policy fills its share of the buffer (shares sum to 1).
        behaviour_noise: beyond the paper, the largest epsilon of a noisy behaviour: every
            offline episode draws epsilon in ``[0, behaviour_noise]`` and replaces each action
            by a random one with that probability, so returns from similar starts spread out
            (default 0: the behaviour as it is).
        buffer_size: trajectories the buffer holds, the paper's N (default 2000). The offline
            buffer is N rollouts; online ones then replace the oldest.
        batch_size: windows per training batch (default 32).
        steps_per_epoch: training batches per epoch (default 100).
        sampler: how trajectories are drawn: ``variance`` (default, the paper), ``length``
            (the original DT; uniform for fixed-length trajectories), ``uniform``,
            ``return`` (beyond the paper: ``p ∝ exp(return / return_temperature)``) or ``top``
            (beyond the paper, filtered behaviour cloning: uniform over the best
            ``top_fraction`` of the buffer's returns, the rest never drawn).
        variance_floor: with ``variance``, added to every weight as a fraction of the mean
            variance, so flat trajectories stay reachable (default 0.05; 0 = the paper's rule).
        return_temperature: with ``return``, how sharply the best returns are favoured
            (default 1.0, in units of episode reward).
        top_fraction: with ``top``, the share of the buffer drawn from (default 0.1, %BC's 10 %).
        top_within: with ``top``, ``buffer`` (default: the best share of the whole buffer) or
            ``plan`` (the best share of each floor plan's trajectories, so every plan stays).
        window_starts: ``full`` (default: windows of K real steps) or ``all`` (the original
            DT: any start, windows past the horizon truncated and left-padded).
        context: steps per window, K (default 10).
        horizon: steps per episode, T (default 10).
        keys: observation keys in a batch, among ``rgb``, ``depth``, ``target``,
            ``target_class`` and ``cached:<encoder>`` (a frozen encoder's features of each
            view, computed into ``<dataset>/features/`` when missing or stale) (default the
            first four; link it to the model's observation keys).
        max_depth: depth clipping in metres (default 10.0).
        view_sizes: ``{"rgb": size, "depth": size}``: views are stored resized to the image
            encoders' input size once at load, not resized every step (RGB rounded to uint8);
            absent keys keep the rendered size (default none; link it to the model's
            ``view_sizes``).
        batch_kind: ``windows`` (default: K-step context windows, the DT), ``transitions``
            (``batch_size`` single steps with their next observation, Q-learning and SAC) or
            ``episodes`` (``batch_size`` whole trajectories with rewards, REINFORCE); link it
            to the model's ``batch_kind``.
        heldout_fraction: share of each training plan's start poses held out for the paper's
            evaluation protocol (split ``train-heldout``), decided per pose by a stable hash
            (:mod:`activeview.envs.episodes`); neither the offline buffer nor the online
            rollouts ever start from them (default 0.2; 0 trains from every start).
        val_episodes: validation episodes, drawn once from the val split (default 200).
        val_batch_size: validation episode ids per batch (default 100).
        teacher: ``None`` (default, the paper) or ``oracle`` (beyond the paper): every window
            also carries ``teacher_q``, the Oracle's exact action values at each step's state,
            for the DT's ``model.teacher_weight`` (soft labels on the buffer's states, the
            student's own rollouts included: DAgger), and ``rollout``, whether the window's
            trajectory is one of the student's (``model.teacher_scope``). Windows only.
        cache_dir: directory of cached offline buffers (default ``"data/buffers"``); ``None``
            disables the cache.
        seed: seed of the offline rollouts, the validation episodes and window sampling
            (default 0).
    """

    def __init__(
        self,
        dataset: str = "data/quickstart",
        categories: Sequence[str] | None = None,
        behaviour: str | dict[str, float] = "expert",
        behaviour_noise: float = 0.0,
        buffer_size: int = 2000,
        batch_size: int = 32,
        steps_per_epoch: int = 100,
        sampler: str = "variance",
        variance_floor: float = 0.05,
        return_temperature: float = 1.0,
        top_fraction: float = 0.1,
        top_within: str = "buffer",
        window_starts: str = "full",
        context: int = 10,
        horizon: int = 10,
        keys: Sequence[str] = OBSERVATION_KEYS,
        max_depth: float = 10.0,
        view_sizes: dict[str, int] | None = None,
        batch_kind: str = "windows",
        heldout_fraction: float = DEFAULT_HELDOUT_FRACTION,
        val_episodes: int = 200,
        val_batch_size: int = 100,
        teacher: str | None = None,
        cache_dir: str | None = "data/buffers",
        seed: int = 0,
    ) -> None:
        super().__init__()
        self.dataset = dataset
        self.categories = None if categories is None else tuple(categories)
        self.behaviour = dict(behaviour) if isinstance(behaviour, Mapping) else {behaviour: 1.0}
        self.behaviour_noise = behaviour_noise
        self.batch_size = batch_size
        self.steps_per_epoch = steps_per_epoch
        self.sampler = sampler
        self.variance_floor = variance_floor
        self.return_temperature = return_temperature
        self.top_fraction = top_fraction
        self.top_within = top_within
        self.window_starts = window_starts
        self.context = context
        self.horizon = horizon
        self.keys = tuple(keys)
        self.max_depth = max_depth
        self.view_sizes = dict(view_sizes or {})
        self.batch_kind = batch_kind
        self.heldout_fraction = heldout_fraction
        self.val_episodes = val_episodes
        self.val_batch_size = val_batch_size
        self.teacher = teacher
        self.cache_dir = cache_dir
        self.seed = seed
        self._check_config(buffer_size)
        self.buffer = TrajectoryBuffer(buffer_size)
        self.bank: SceneBank | None = None
        self.oracle_teacher: OracleValues | None = None
        self.train_episode_ids: np.ndarray | None = None
        self.heldout_episode_ids: np.ndarray | None = None
        self.val_episode_ids: np.ndarray | None = None
        self.dataset_key: str | None = None
        self.world_hash: str | None = None
        self._restored_key: str | None = None

    def setup(self, stage: str | None = None) -> None:
        """Load the bank and episodes, and collect the offline buffer unless one was restored.

        Runs once whatever the stage; later calls do nothing.
        """
        if self.bank is not None:
            return
        # Views only when the model reads pixels; cached features are computed on first use.
        bank = load_bank(
            self.dataset,
            self.categories,
            splits=["train", "val"],
            images=bool(set(IMAGE_KEYS) & set(self.keys)),
            features=[name for key in self.keys if (name := cached_name(key)) is not None],
            view_sizes=self.view_sizes,
        )
        manifest = read_manifest(Path(self.dataset))
        self.world_hash = manifest["world_hash"]
        self.dataset_key = stable_hash(
            {
                "world_hash": manifest["world_hash"],
                "detector_checksum": manifest["detector_checksum"],
                "categories": sorted(self.categories or manifest["world"]["categories"]),
                "heldout_fraction": self.heldout_fraction,
            }
        )
        self._check_restored_key()
        # Training starts exclude the held-out ones: collection and online rollouts use these.
        self.train_episode_ids = select_episodes(
            bank, self.categories, "train", self.heldout_fraction
        )
        self.heldout_episode_ids = episode_ids(
            bank, self.categories, HELDOUT_SPLIT, self.heldout_fraction
        )
        val_pool = select_episodes(bank, self.categories, "val")
        self.val_episode_ids = sample_episodes(val_pool, self.val_episodes, self.seed)
        logger.info(
            "%s: %d train episodes (%d more held out), %d val episodes (%d drawn for validation)",
            self.dataset,
            self.train_episode_ids.size,
            self.heldout_episode_ids.size,
            val_pool.size,
            self.val_episodes,
        )
        if len(self.buffer) == 0:
            self.buffer.extend(self._collect_offline(bank))
        if self.teacher is not None:
            # The Oracle solved once for every training target: any buffer state gets its Q*.
            self.oracle_teacher = OracleValues.build(bank, self.train_episode_ids, self.horizon)
        self.bank = bank

    def _collect_offline(self, bank: SceneBank) -> Trajectories:
        """The offline buffer: each behaviour policy's share of N rollouts, in order."""
        names = list(self.behaviour)
        counts = behaviour_counts(list(self.behaviour.values()), self.buffer.capacity)
        # One seed for a single behaviour, as before mixtures existed: its cache stays valid.
        seeds = [self.seed] if len(names) == 1 else [self.seed + i for i in range(len(names))]
        parts = [
            collect_trajectories(
                bank,
                name,
                self.train_episode_ids,
                n=count,
                horizon=self.horizon,
                seed=seed,
                cache_dir=None if self.cache_dir is None else Path(self.cache_dir),
                dataset_key=self.dataset_key,
                noise=self.behaviour_noise,
            )
            for name, count, seed in zip(names, counts, seeds, strict=True)
            if count > 0
        ]
        return functools.reduce(Trajectories.concat, parts)

    @property
    def window_spec(self) -> WindowSpec:
        """How training batches are drawn from the buffer (its ``weights`` for diagnostics)."""
        return WindowSpec(
            sampler=self.sampler,
            variance_floor=self.variance_floor,
            return_temperature=self.return_temperature,
            top_fraction=self.top_fraction,
            top_within=self.top_within,
            batch_size=self.batch_size,
            context=self.context,
            window_starts=self.window_starts,
            keys=self.keys,
            max_depth=self.max_depth,
        )

    def train_dataloader(self) -> DataLoader:
        spec = self.window_spec
        args = (self._bank(), self.buffer, self.steps_per_epoch, spec, self.seed, self._position)
        stream = STREAMS[self.batch_kind](*args, teacher=self.oracle_teacher)
        return DataLoader(stream, batch_size=None, num_workers=0)

    def val_dataloader(self) -> DataLoader:
        self._bank()  # the val episodes are drawn in setup
        return DataLoader(
            EpisodeIds(self.val_episode_ids), batch_size=self.val_batch_size, shuffle=False
        )

    def add_trajectories(self, trajectories: Trajectories) -> None:
        """Append (online) trajectories to the buffer, evicting the oldest."""
        self.buffer.extend(trajectories)

    def state_dict(self) -> dict[str, Any]:
        """The buffer as tensors and plain data: checkpoints load with ``weights_only=True``."""
        state = self.buffer.state_dict()
        if "trajectories" in state:
            state["trajectories"] = {
                name: torch.from_numpy(array) for name, array in state["trajectories"].items()
            }
        return {"dataset_key": self.dataset_key, "buffer": state}

    def load_state_dict(self, state_dict: dict[str, Any]) -> None:
        buffer = dict(state_dict["buffer"])
        if "trajectories" in buffer:
            buffer["trajectories"] = {
                name: np.asarray(value) for name, value in buffer["trajectories"].items()
            }
            horizon = buffer["trajectories"]["action"].shape[1]
            if horizon != self.horizon:
                raise ValueError(
                    f"the saved buffer holds trajectories of {horizon} steps but data.horizon is "
                    f"{self.horizon}: resume with the same data.horizon"
                )
        self.buffer.load_state_dict(buffer)
        self._restored_key = state_dict["dataset_key"]
        if self.dataset_key is not None:
            self._check_restored_key()

    def _check_config(self, buffer_size: int) -> None:
        """One-line ValueErrors naming the ``data.*`` key, before any work is done."""
        for name in self.categories or ():
            try:
                category_index(name)
            except ValueError as error:
                raise ValueError(f"data.categories: {error}") from None
        unknown = [name for name in self.behaviour if name not in POLICIES]
        if unknown:
            raise ValueError(
                f"unknown data.behaviour {unknown[0]!r}: expected one of {', '.join(POLICIES)} "
                "or a mapping of them to shares"
            )
        shares = np.array(list(self.behaviour.values()), dtype=np.float64)
        if (shares < 0).any() or not np.isclose(shares.sum(), 1.0):
            raise ValueError(
                f"data.behaviour shares must be non-negative and sum to 1, got {self.behaviour}"
            )
        if not 0.0 <= self.behaviour_noise <= 1.0:
            raise ValueError(
                f"data.behaviour_noise (an epsilon) must lie in [0, 1], got {self.behaviour_noise}"
            )
        positive = {
            "data.buffer_size": buffer_size,
            "data.batch_size": self.batch_size,
            "data.steps_per_epoch": self.steps_per_epoch,
            "data.context": self.context,
            "data.horizon": self.horizon,
            "data.val_episodes": self.val_episodes,
            "data.val_batch_size": self.val_batch_size,
        }
        for key, value in positive.items():
            if value < 1:
                raise ValueError(f"{key} must be at least 1, got {value}")
        if buffer_size < self.batch_size:
            raise ValueError(
                f"data.buffer_size (N={buffer_size}) is smaller than data.batch_size "
                f"({self.batch_size}): raise data.buffer_size or lower data.batch_size"
            )
        if self.sampler not in SAMPLERS:
            raise ValueError(
                f"unknown data.sampler {self.sampler!r}: expected one of {', '.join(SAMPLERS)}"
            )
        if not self.variance_floor >= 0:
            raise ValueError(f"data.variance_floor must be non-negative, got {self.variance_floor}")
        if not self.return_temperature > 0:
            raise ValueError(
                f"data.return_temperature must be positive, got {self.return_temperature}"
            )
        if not 0 < self.top_fraction <= 1:
            raise ValueError(f"data.top_fraction must lie in (0, 1], got {self.top_fraction}")
        if self.top_within not in TOP_WITHIN:
            raise ValueError(
                f"unknown data.top_within {self.top_within!r}: expected one of "
                f"{', '.join(TOP_WITHIN)}"
            )
        check_window_starts(self.window_starts)
        if self.context > self.horizon:
            raise ValueError(
                f"data.context ({self.context}) exceeds data.horizon ({self.horizon}): a window "
                "cannot be longer than an episode"
            )
        check_observation_keys(self.keys)
        if self.batch_kind not in STREAMS:
            raise ValueError(
                f"unknown data.batch_kind {self.batch_kind!r}: expected one of {', '.join(STREAMS)}"
            )
        if self.teacher is not None and self.teacher not in TEACHERS:
            raise ValueError(
                f"unknown data.teacher {self.teacher!r}: expected null or one of "
                f"{', '.join(TEACHERS)}"
            )
        if self.teacher is not None and self.batch_kind != "windows":
            raise ValueError(
                f"data.teacher labels context windows, not data.batch_kind={self.batch_kind!r}: "
                "set data.teacher: null for this method"
            )
        if not self.max_depth > 0:
            raise ValueError(f"data.max_depth must be positive, got {self.max_depth}")
        if self.seed < 0:
            raise ValueError(f"data.seed must be non-negative, got {self.seed}")
        check_heldout_fraction(self.heldout_fraction)

    def _check_restored_key(self) -> None:
        if self._restored_key is not None and self._restored_key != self.dataset_key:
            raise ValueError(
                f"the saved buffer was collected on another dataset or category selection than "
                f"data.dataset={self.dataset!r}, data.categories={self.categories}: resume with "
                "the ones it was trained with"
            )

    def _bank(self) -> SceneBank:
        if self.bank is None:
            raise RuntimeError("TrajectoryDataModule.setup() has not run: call it first")
        return self.bank

    def _position(self) -> tuple[int, int]:
        """(global rank, current epoch) of the attached trainer, (0, 0) without one."""
        if self.trainer is None:
            return 0, 0
        return int(self.trainer.global_rank), int(self.trainer.current_epoch)
