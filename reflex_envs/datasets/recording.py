"""Benchmark episodes with every step kept: the raw env's observations, actions and rewards.

:func:`record_cell` is a backend task (:mod:`~reflex_envs.benchmarking.backends`): it runs each
:class:`~reflex_envs.benchmarking.EpisodeJob` of a cell exactly as the benchmark does
(:func:`~reflex_envs.benchmarking.episodes.run_job`: fresh env, fresh policy, the job's seed)
inside a :class:`StepRecorder`, and returns each episode's steps with its benchmark record, so a
recording holds the same episodes, bit for bit, whatever the backend and the worker count.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np

from reflex_envs.benchmarking.episodes import EpisodeJob, EpisodeRecord, run_job


@dataclass(frozen=True)
class EpisodeSteps:
    """One episode's steps as the raw env produced them (n steps, n + 1 observations)."""

    observations: dict[str, np.ndarray]
    """Each observation key stacked over reset and the n steps: shape (n + 1, *key shape)."""
    actions: np.ndarray
    """The n actions the env received, shape (n, action dim), its dtype (float32)."""
    rewards: np.ndarray
    terminations: np.ndarray
    truncations: np.ndarray

    def __len__(self) -> int:
        return len(self.actions)


@dataclass(frozen=True)
class RecordedEpisode:
    """An episode's steps and its benchmark record (the outcome metrics of the final info)."""

    job: EpisodeJob
    record: EpisodeRecord
    steps: EpisodeSteps


class StepRecorder(gym.Wrapper):
    """Keeps every observation, action, reward, termination and truncation of the episode
    since the latest reset; changes nothing the env returns. Info (privileged state) is not
    kept."""

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        self._obs: list[dict[str, np.ndarray]] = []
        self._actions: list[np.ndarray] = []
        self._rewards: list[float] = []
        self._terminations: list[bool] = []
        self._truncations: list[bool] = []

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        obs, info = self.env.reset(**kwargs)
        self._obs = [_copy(obs)]
        self._actions, self._rewards, self._terminations, self._truncations = [], [], [], []
        return obs, info

    def step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        # The env gets the action in its space's dtype (float32), the one that is kept, so a
        # replay of the kept actions is the same episode (the shipped policies act in float32).
        sent = np.array(action, dtype=self.action_space.dtype).reshape(self.action_space.shape)
        obs, reward, terminated, truncated, info = self.env.step(sent)
        self._actions.append(sent)
        self._obs.append(_copy(obs))
        self._rewards.append(float(reward))
        self._terminations.append(bool(terminated))
        self._truncations.append(bool(truncated))
        return obs, reward, terminated, truncated, info

    def steps(self) -> EpisodeSteps:
        """The steps since the latest reset."""
        if not self._obs:
            raise RuntimeError("StepRecorder.steps() before any reset")
        return EpisodeSteps(
            observations={k: np.stack([o[k] for o in self._obs]) for k in self._obs[0]},
            actions=np.stack(self._actions) if self._actions else np.empty(
                (0, *self.action_space.shape), self.action_space.dtype),  # fmt: skip
            rewards=np.array(self._rewards, dtype=np.float64),
            terminations=np.array(self._terminations, dtype=bool),
            truncations=np.array(self._truncations, dtype=bool),
        )


def _copy(obs: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    return {k: np.array(v, copy=True) for k, v in obs.items()}


def record_job(job: EpisodeJob) -> RecordedEpisode:
    """Run ``job`` as the benchmark does, keeping its steps."""
    recorders: list[StepRecorder] = []

    def wrap(env: gym.Env) -> gym.Env:
        recorders.append(StepRecorder(env))
        return recorders[-1]

    record = run_job(job, wrap)
    return RecordedEpisode(job, record, recorders[0].steps())


def record_cell(jobs: Sequence[EpisodeJob]) -> list[RecordedEpisode]:
    """The backend task of a recording: each job of the cell, recorded (:func:`record_job`)."""
    return [record_job(job) for job in jobs]
