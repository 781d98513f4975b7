"""Demonstrations for behaviour cloning: (observation, action) pairs of the raw Grasp env.

From a Minari dataset recorded by reflex-record-dataset, each episode contributes the steps up to
and including its lift request: the env runs the scripted lift test after it and ignores the
policy's joint commands, so those steps teach nothing. :class:`Demonstrations` is a plain
in-memory set of arrays, so DAgger's relabelled steps (:mod:`~reflex_envs.training.dagger`)
join the recorded ones.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from reflex_envs.learned import ObservationNormalizer

LIFT = -1
"""Index of the lift request in a Grasp action: its last entry, whatever the hand."""


@dataclass(frozen=True)
class Demonstrations:
    """Observations (key -> (n, *shape) float32) and the expert's actions (n, 16) float32."""

    observations: dict[str, np.ndarray]
    actions: np.ndarray
    episodes: int
    """Episodes the steps come from."""

    def __len__(self) -> int:
        return len(self.actions)

    @property
    def lift_requests(self) -> int:
        """Steps whose action asks for the lift test."""
        return int(np.count_nonzero(self.actions[:, LIFT] > 0.0))

    def __add__(self, other: Demonstrations) -> Demonstrations:
        return Demonstrations(
            {k: np.concatenate([v, other.observations[k]]) for k, v in self.observations.items()},
            np.concatenate([self.actions, other.actions]),
            self.episodes + other.episodes,
        )

    def take(self, index: np.ndarray) -> Demonstrations:
        """The steps ``index`` selects (episodes counted as before)."""
        obs = {k: v[index] for k, v in self.observations.items()}
        return Demonstrations(obs, self.actions[index], self.episodes)

    def normalizer(self, clip_obs: float = 10.0, epsilon: float = 1e-8) -> ObservationNormalizer:
        """Per-key mean and variance of the observations, frozen (as VecNormalize's)."""
        return ObservationNormalizer(
            {k: v.astype(np.float64).mean(axis=0) for k, v in self.observations.items()},
            {k: v.astype(np.float64).var(axis=0) for k, v in self.observations.items()},
            clip_obs,
            epsilon,
        )


def until_lift(actions: np.ndarray) -> int:
    """Steps of an episode that the policy controls: up to and including its first lift
    request (all of them without one)."""
    lifts = np.flatnonzero(np.asarray(actions)[:, LIFT] > 0.0)
    return int(lifts[0]) + 1 if lifts.size else len(actions)


def from_episodes(episodes: Iterable[tuple[Mapping[str, np.ndarray], np.ndarray]],
                  cut_at_lift: bool = True) -> Demonstrations:  # fmt: skip
    """Demonstrations of (observations (n + 1 per key), actions (n)) episodes: the observation
    each action answered, up to the lift request (:func:`until_lift`) with ``cut_at_lift``."""
    obs: dict[str, list[np.ndarray]] = {}
    acts: list[np.ndarray] = []
    count = 0
    for observations, actions in episodes:
        n = until_lift(actions) if cut_at_lift else len(actions)
        for k, v in observations.items():
            obs.setdefault(k, []).append(np.asarray(v[:n], dtype=np.float32))
        acts.append(np.asarray(actions[:n], dtype=np.float32))
        count += 1
    if not acts:
        raise ValueError("no episodes to learn from")
    return Demonstrations({k: np.concatenate(v) for k, v in obs.items()},
                          np.concatenate(acts), count)  # fmt: skip


def from_dataset(dataset: Any, successful_only: bool = True,
                 indices: Sequence[int] | None = None) -> Demonstrations:  # fmt: skip
    """The demonstrations of a Minari dataset recorded by reflex-record-dataset: every episode
    of ``indices`` (default all), only the lift successes with ``successful_only``."""
    indices = list(range(dataset.total_episodes) if indices is None else indices)
    metadata = list(dataset.storage.get_episode_metadata(indices))
    if successful_only:
        if any("is_success" not in m for m in metadata):
            raise ValueError("successful_only needs episodes recorded by reflex-record-dataset")
        indices = [i for i, m in zip(indices, metadata, strict=True) if bool(m["is_success"])]
    episodes = dataset.storage.get_episodes(indices)
    return from_episodes((e["observations"], e["actions"]) for e in episodes)
