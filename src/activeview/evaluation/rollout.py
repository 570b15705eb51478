"""Run a batched policy over episodes of a batched env and keep what every step produced."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, fields

import numpy as np

from activeview.envs.batched import BatchedEnv
from activeview.policies.base import Policy, Seed


@dataclass(frozen=True)
class Rollout:
    """Per-episode, per-step outcomes of E episodes of T steps each.

    Step ``t`` reaches ``pose[:, t + 1]`` by ``action[:, t]`` and is scored there:
    ``reward`` is the target's detection score, ``matched_detections`` the confident
    target-class detections hitting the target, ``class_detections`` all confident
    detections of the target's class.
    """

    episode: np.ndarray  # (E,) int64, index into bank.episodes
    pose: np.ndarray  # (E, T + 1) int64, the start pose first
    action: np.ndarray  # (E, T) int64
    reward: np.ndarray  # (E, T) float32
    matched_detections: np.ndarray  # (E, T) int16
    class_detections: np.ndarray  # (E, T) int16

    @property
    def hit(self) -> np.ndarray:
        """(E, T) whether the target was detected (a confident, IoU >= 0.5 detection)."""
        return self.matched_detections > 0

    @property
    def total_reward(self) -> np.ndarray:
        """(E,) episode return."""
        return self.reward.sum(axis=1, dtype=np.float64)

    def take(self, index: np.ndarray) -> Rollout:
        """The episodes selected by ``index`` (a boolean mask or integer indices)."""
        return Rollout(**{f.name: getattr(self, f.name)[index] for f in fields(self)})

    @classmethod
    def concat(cls, rollouts: Sequence[Rollout]) -> Rollout:
        """The episodes of ``rollouts`` in order (same horizon)."""
        return cls(
            **{f.name: np.concatenate([getattr(r, f.name) for r in rollouts]) for f in fields(cls)}
        )


def rollout(policy: Policy, env: BatchedEnv, episode_ids: np.ndarray, seed: Seed) -> Rollout:
    """Play ``policy`` over the bank episodes ``episode_ids``, all at once, for ``env.horizon``."""
    obs, info = env.reset(episode_ids)
    policy.reset(env.bank, info["pose"], info["slot"], env.horizon, seed)
    poses, actions, rewards, matched, classes = [info["pose"]], [], [], [], []
    for t in range(env.horizon):
        action = policy.act(obs, info, t)
        obs, reward, _, _, info = env.step(action)
        poses.append(info["pose"])
        actions.append(action)
        rewards.append(reward)
        matched.append(info["matched_detections"])
        classes.append(info["class_detections"])
    return Rollout(
        episode=info["episode_id"],
        pose=np.stack(poses, axis=1),
        action=np.stack(actions, axis=1),
        reward=np.stack(rewards, axis=1),
        matched_detections=np.stack(matched, axis=1),
        class_detections=np.stack(classes, axis=1),
    )


def rollout_batches(
    policy: Policy, env: BatchedEnv, episode_ids: np.ndarray, seed: int, batch_size: int
) -> Rollout:
    """:func:`rollout` over ``episode_ids`` in batches of at most ``batch_size`` episodes (to
    bound memory), batch ``i`` seeded by ``SeedSequence([seed, i])``."""
    batches = [
        rollout(
            policy, env, episode_ids[start : start + batch_size], np.random.SeedSequence([seed, i])
        )
        for i, start in enumerate(range(0, len(episode_ids), batch_size))
    ]
    return Rollout.concat(batches)
