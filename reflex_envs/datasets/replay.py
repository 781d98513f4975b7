"""Replay a recorded episode's actions in a fresh env reset with its seed, and compare.

The envs are deterministic given the seed (every random draw comes from ``env.np_random``), so
a faithful recording replays to the same observations and rewards, bit for bit.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

from reflex_envs.datasets.recording import EpisodeSteps, StepRecorder


@dataclass(frozen=True)
class ReplayCheck:
    """How a replay compares with its recording."""

    steps: int
    observations_equal: bool
    """Every observation key equal, bit for bit, at every step (reset first)."""
    rewards_equal: bool
    ends_equal: bool
    """The same terminations and truncations."""
    first_mismatch: int | None
    """The first observation index (0: reset) that differs; None if none."""

    @property
    def identical(self) -> bool:
        return self.observations_equal and self.rewards_equal and self.ends_equal


def replay_steps(env: gym.Env, seed: int, actions: np.ndarray) -> EpisodeSteps:
    """Reset ``env`` with ``seed`` and step it through ``actions``; the steps it produced."""
    recorder = StepRecorder(env)
    recorder.reset(seed=seed)
    for action in actions:
        _, _, terminated, truncated, _ = recorder.step(action)
        if terminated or truncated:
            break
    return recorder.steps()


def compare(recorded: EpisodeSteps, replayed: EpisodeSteps) -> ReplayCheck:
    """Compare a recording with its replay, key by key."""
    n = min(len(recorded), len(replayed)) + 1
    mismatch = [
        int(np.argmax(~np.all(a[:n] == b[:n], axis=tuple(range(1, a.ndim)))))
        for key in recorded.observations
        for a, b in [(recorded.observations[key], replayed.observations[key])]
        if not np.array_equal(a[:n], b[:n])
    ]
    same_length = len(recorded) == len(replayed)
    first = min(mismatch) if mismatch else (None if same_length else n)
    return ReplayCheck(
        steps=len(recorded),
        observations_equal=not mismatch and same_length,
        rewards_equal=same_length and np.array_equal(recorded.rewards, replayed.rewards),
        ends_equal=same_length and np.array_equal(recorded.terminations, replayed.terminations)
        and np.array_equal(recorded.truncations, replayed.truncations),
        first_mismatch=first,
    )


def episode_steps(episode: Any) -> EpisodeSteps:
    """A Minari ``EpisodeData`` as :class:`EpisodeSteps`."""
    return EpisodeSteps(
        observations={k: np.asarray(v) for k, v in episode.observations.items()},
        actions=np.asarray(episode.actions),
        rewards=np.asarray(episode.rewards, dtype=np.float64),
        terminations=np.asarray(episode.terminations, dtype=bool),
        truncations=np.asarray(episode.truncations, dtype=bool),
    )


def replay_episode(dataset: Any, index: int, env: gym.Env | None = None) -> ReplayCheck:
    """Replay episode ``index`` of a Minari ``dataset`` (one recorded here) in ``env``, or in
    a fresh env of the recorded id and kwargs (``dataset.recover_environment()``)."""
    episode = dataset[index]
    seed = episode_seed(dataset, index)
    own = env is None
    env = dataset.recover_environment() if own else env
    try:
        replayed = replay_steps(env, seed, np.asarray(episode.actions))
    finally:
        if own:
            env.close()
    return compare(episode_steps(episode), replayed)


def episode_seed(dataset: Any, index: int) -> int:
    """The reset seed of episode ``index`` (Minari's episode metadata ``seed``)."""
    (metadata,) = dataset.storage.get_episode_metadata([index])
    if metadata.get("seed") is None:
        raise ValueError(f"episode {index} of {dataset.spec.dataset_id} has no seed")
    return int(metadata["seed"])
