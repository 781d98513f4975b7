"""Run a policy on an environment for one episode: the loop every script and benchmark shares."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import gymnasium as gym
import numpy as np


@runtime_checkable
class Policy(Protocol):
    """Anything with Stable-Baselines3's ``predict``; an SB3 model satisfies it unchanged.

    ``observation`` is one observation of the env's space, or a batch of them (a leading axis on
    every entry); ``predict`` returns an action of matching batch shape and the recurrent state.
    """

    def predict(
        self,
        observation: Any,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]: ...


StepCallback = Callable[[dict[str, np.ndarray], dict[str, Any]], None]
"""``on_step(observation, info)``: sees every observation and info of an episode, reset first."""


@dataclass
class EpisodeResult:
    """What one episode produced."""

    seed: int | None
    steps: int
    episode_return: float
    terminated: bool
    truncated: bool
    final_info: dict[str, Any]
    observations: list[dict[str, np.ndarray]] = field(default_factory=list)
    """Every observation from reset to the last step, when recorded."""

    @property
    def is_success(self) -> bool:
        return bool(self.final_info.get("is_success", False))


def run_episode(
    env: gym.Env,
    policy: Policy,
    seed: int | None = None,
    options: dict[str, Any] | None = None,
    record: bool = False,
    on_step: StepCallback | None = None,
) -> EpisodeResult:
    """Reset ``env`` with ``seed`` and step ``policy`` until termination or truncation.

    A policy with a ``reset()`` method is reset first; the policy sees observations only.
    ``on_step(obs, info)``, if given, is called after the reset and after every step (to collect
    privileged metrics or render frames); it must not touch the env's state.
    """
    if hasattr(policy, "reset"):
        policy.reset()
    obs, info = env.reset(seed=seed, options=options)
    observations = [obs] if record else []
    if on_step is not None:
        on_step(obs, info)
    state = None
    episode_start = np.ones(1, dtype=bool)
    total, steps = 0.0, 0
    terminated = truncated = False
    while not (terminated or truncated):
        action, state = policy.predict(obs, state, episode_start, True)
        episode_start = np.zeros(1, dtype=bool)
        obs, reward, terminated, truncated, info = env.step(action)
        total += float(reward)
        steps += 1
        if record:
            observations.append(obs)
        if on_step is not None:
            on_step(obs, info)
    return EpisodeResult(seed, steps, total, terminated, truncated, info, observations)
