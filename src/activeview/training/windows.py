"""Context windows of K steps drawn from trajectories, gathered into one torch batch.

A batch is built with a handful of fancy-indexing gathers: a (B, K) index of steps with its
padding mask, the trajectories' poses, actions and returns-to-go at those steps, then the bank's
views and detections at the real steps' poses (see docs of :func:`gather_batch` for the format).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch

from activeview.data.bank import SceneBank
from activeview.data.features import FEATURE_ENCODERS, attached_features, cached_name
from activeview.envs.batched import TARGET_FIELDS, target_observation
from activeview.evaluation.diagnostics import OracleValues
from activeview.training.buffer import Trajectories, returns_to_go

WINDOW_STARTS = ("full", "all")
OBSERVATION_KEYS = ("rgb", "depth", "target", "target_class")
IMAGE_KEYS = ("rgb", "depth")


def check_window_starts(starts: str) -> None:
    if starts not in WINDOW_STARTS:
        raise ValueError(
            f"unknown data.window_starts {starts!r}: expected one of {', '.join(WINDOW_STARTS)}"
        )


def check_observation_keys(keys: Sequence[str]) -> None:
    """Keys are the env's observation parts or ``cached:<encoder>`` features of a view."""
    unknown = [
        key
        for key in keys
        if key not in OBSERVATION_KEYS and cached_name(key) not in FEATURE_ENCODERS
    ]
    if unknown or len(set(keys)) != len(keys):
        cached = ", ".join(f"cached:{name}" for name in FEATURE_ENCODERS)
        raise ValueError(
            f"data.keys must be distinct names among {', '.join(OBSERVATION_KEYS)}, {cached}; "
            f"got {list(keys)}"
        )


def cached_features(bank: SceneBank, pose: np.ndarray, keys: Sequence[str]) -> dict:
    """``cached:<encoder>`` (N, F) float16 features of the views at ``pose``, per such key."""
    return {
        key: attached_features(bank, name)[pose]
        for key in keys
        if (name := cached_name(key)) is not None
    }


def sample_windows(
    rng: np.random.Generator,
    probabilities: np.ndarray,
    batch_size: int,
    context: int,
    horizon: int,
    starts: str = "full",
) -> tuple[np.ndarray, np.ndarray]:
    """(B,) trajectory indices drawn with replacement from ``probabilities`` and (B,) start steps.

    ``"full"``: starts uniform in ``[0, T - K]``, so every window holds K real steps. That covers
    every context the policy sees when acting: steps ``0..t`` (a window from 0) while
    ``t < K - 1``, the last K steps afterwards. ``"all"`` (the original DT): starts uniform in
    ``[0, T - 1]``; windows running past T are truncated there and left-padded to K.
    """
    check_window_starts(starts)
    if not 1 <= context <= horizon:
        raise ValueError(f"data.context ({context}) must lie in [1, data.horizon={horizon}]")
    traj = rng.choice(len(probabilities), size=batch_size, p=probabilities)
    last = horizon - context if starts == "full" else horizon - 1
    return traj.astype(np.int64), rng.integers(0, last + 1, size=batch_size, dtype=np.int64)


def gather_batch(
    bank: SceneBank,
    trajectories: Trajectories,
    traj: np.ndarray,
    start: np.ndarray,
    context: int,
    keys: Sequence[str],
    max_depth: float,
    teacher: OracleValues | None = None,
) -> dict[str, torch.Tensor]:
    """Steps ``start .. min(start + K, T) - 1`` of the trajectories ``traj`` as a batch of B.

    Always ``rtg`` (B,K) float32, ``timestep`` (B,K) int64, ``action`` (B,K) int64 and ``mask``
    (B,K) bool (True = real step); per ``keys``: ``rgb`` (B,K,3,H,W) uint8, ``depth``
    (B,K,1,H,W) float16 metres clipped to ``max_depth``, ``target`` (B,K,9) float32 (the env's
    ``TARGET_FIELDS``: detector box and score, visible box), ``target_class`` (B,K) int64 and
    ``cached:<encoder>`` (B,K,F) float16 (the bank's attached features of those views); with a
    ``teacher``, ``teacher_q`` (B,K,A) float32, the Oracle's ``Q*`` at each step's state.
    Observation j of a window is the env's observation at the pose its step starts from.
    Windows that run past the horizon are left-padded: padded positions hold zeros everywhere
    and ``mask`` False.
    """
    check_observation_keys(keys)
    if any(key in IMAGE_KEYS for key in keys) and not bank.has_images:
        raise ValueError("this scene bank was loaded without images: load it with images=True")
    horizon = trajectories.horizon
    if start.min() < 0 or start.max() >= horizon:
        raise ValueError(
            f"window starts must lie in [0, {horizon}), got {start.min()}..{start.max()}"
        )
    batch = traj.shape[0]
    padding = context - np.minimum(context, horizon - start)  # (B,)
    position = np.arange(context)
    mask = position[None, :] >= padding[:, None]  # (B, K)
    step = np.where(mask, start[:, None] + position[None, :] - padding[:, None], 0)
    rows = traj[:, None]

    rtg = np.take_along_axis(returns_to_go(trajectories.reward[traj]), step, axis=1)
    out = {
        "rtg": np.where(mask, rtg, np.float32(0)),
        "timestep": np.where(mask, step, 0),
        "action": np.where(mask, trajectories.action[rows, step], 0),
        "mask": mask,
    }
    # Observations are gathered for real steps only and scattered into zeroed arrays.
    pose = trajectories.pose[rows, step][mask]
    slot = np.broadcast_to(trajectories.slot[rows], (batch, context))[mask]
    if "rgb" in keys:
        height, width = bank.image_size
        rgb = np.zeros((batch, context, 3, height, width), dtype=np.uint8)
        rgb[mask] = bank.rgb[pose].transpose(0, 3, 1, 2)
        out["rgb"] = rgb
    if "depth" in keys:
        height, width = bank.depth_size
        depth = np.zeros((batch, context, 1, height, width), dtype=bank.depth.dtype)
        depth[mask, 0] = bank.depth[pose]
        out["depth"] = depth
    if "target" in keys:
        target = np.zeros((batch, context, len(TARGET_FIELDS)), dtype=np.float32)
        target[mask] = target_observation(bank, pose, slot)
        out["target"] = target
    if "target_class" in keys:
        target_class = np.zeros((batch, context), dtype=np.int64)
        target_class[mask] = bank.target_class(pose, slot)
        out["target_class"] = target_class
    for key, features in cached_features(bank, pose, keys).items():
        out[key] = np.zeros((batch, context, features.shape[1]), dtype=features.dtype)
        out[key][mask] = features
    if teacher is not None:
        episode = np.broadcast_to(trajectories.episode[rows], (batch, context))[mask]
        values = teacher.action_values(episode, pose, step[mask])
        out["teacher_q"] = np.zeros((batch, context, values.shape[1]), dtype=np.float32)
        out["teacher_q"][mask] = values
    return to_tensors(out, max_depth)


NEXT = "next_"  # prefix of the next observation's keys in a transition batch


def to_tensors(arrays: dict[str, np.ndarray], max_depth: float) -> dict[str, torch.Tensor]:
    """Tensors of a batch's arrays, every ``*depth`` clipped to ``[0, max_depth]``.

    Depth stays in the bank's float16 (half the bytes; the encoder computes in float32) and is
    clipped by torch: numpy's float16 arithmetic is emulated, five times slower here.
    """
    out = {key: torch.from_numpy(np.ascontiguousarray(value)) for key, value in arrays.items()}
    for key in out:
        if key.endswith("depth"):
            out[key].clamp_(0.0, max_depth)
    return out


def gather_observations(
    bank: SceneBank, pose: np.ndarray, slot: np.ndarray, keys: Sequence[str]
) -> dict[str, np.ndarray]:
    """The observations at ``pose`` (N,) for target ``slot`` (N,), one per key of ``keys``:
    ``rgb`` (N,3,H,W) uint8, ``depth`` (N,1,H,W) float16 metres as stored (:func:`to_tensors`
    clips it), ``target`` (N,9) float32 (the env's ``TARGET_FIELDS``) and ``target_class`` (N,)
    int64 (the layout of :func:`gather_batch`, unbatched).
    """
    check_observation_keys(keys)
    if any(key in IMAGE_KEYS for key in keys) and not bank.has_images:
        raise ValueError("this scene bank was loaded without images: load it with images=True")
    out: dict[str, np.ndarray] = {}
    if "rgb" in keys:
        out["rgb"] = bank.rgb[pose].transpose(0, 3, 1, 2)
    if "depth" in keys:
        out["depth"] = bank.depth[pose][:, None]
    if "target" in keys:
        out["target"] = target_observation(bank, pose, slot).astype(np.float32)
    if "target_class" in keys:
        out["target_class"] = bank.target_class(pose, slot).astype(np.int64)
    return out | cached_features(bank, pose, keys)


def gather_transitions(
    bank: SceneBank,
    trajectories: Trajectories,
    traj: np.ndarray,
    step: np.ndarray,
    keys: Sequence[str],
    max_depth: float,
) -> dict[str, torch.Tensor]:
    """Transitions ``(o_t, a_t, r_t, o_{t+1}, done)`` at steps ``step`` of trajectories ``traj``.

    ``o_t`` is the observation at ``pose[:, t]`` in the keys of :func:`gather_observations`
    (B,...) plus ``timestep`` (B,) int64; ``o_{t+1}`` the one at ``pose[:, t + 1]`` under the
    same keys prefixed ``next_``, its ``next_timestep`` capped at T - 1 (it is never used after
    the last step). ``action`` (B,) int64, ``reward`` (B,) float32 (the score at the pose
    reached) and ``done`` (B,) bool, True at t = T - 1: the episode ends by time there, so a
    Q-learning target must not bootstrap from it.
    """
    horizon = trajectories.horizon
    if step.size and (step.min() < 0 or step.max() >= horizon):
        raise ValueError(f"transition steps must lie in [0, {horizon}), got {step.min()}..")
    batch = traj.shape[0]
    pose = np.concatenate([trajectories.pose[traj, step], trajectories.pose[traj, step + 1]])
    slot = np.tile(trajectories.slot[traj], 2)
    both = gather_observations(bank, pose, slot, keys)
    out = {key: value[:batch] for key, value in both.items()}
    out |= {NEXT + key: value[batch:] for key, value in both.items()}
    out["timestep"] = step.astype(np.int64)
    out[NEXT + "timestep"] = np.minimum(step + 1, horizon - 1).astype(np.int64)
    out["action"] = trajectories.action[traj, step]
    out["reward"] = trajectories.reward[traj, step]
    out["done"] = step == horizon - 1
    return to_tensors(out, max_depth)


def gather_episodes(
    bank: SceneBank,
    trajectories: Trajectories,
    traj: np.ndarray,
    keys: Sequence[str],
    max_depth: float,
) -> dict[str, torch.Tensor]:
    """The whole trajectories ``traj`` as one window of T steps each, with their rewards.

    The :func:`gather_batch` format for K = T from step 0 (``mask`` all True), plus ``reward``
    (B,T) float32, what a Monte Carlo policy gradient needs for its discounted returns.
    """
    horizon = trajectories.horizon
    start = np.zeros(traj.shape[0], dtype=np.int64)
    out = gather_batch(bank, trajectories, traj, start, horizon, keys, max_depth)
    out["reward"] = torch.from_numpy(np.ascontiguousarray(trajectories.reward[traj]))
    return out
