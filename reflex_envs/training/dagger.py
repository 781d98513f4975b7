"""DAgger-style relabelling: the learner drives, the expert labels what the learner visits.

Each episode runs the learner (a policy spec, e.g. the ``PATH.zip`` of the model being trained)
on a fresh env, in the evaluation's episode loop (:func:`~reflex_envs.evaluation.run_episode`);
the expert (``cfgd``) runs in shadow (:class:`ShadowedLearner`): it sees every observation of
the episode, in order, so its mode machine (closing, adjusting, lift) follows the learner's
episode, and its action on each observation is that observation's label. Labels stop at the
learner's lift request (after it the env runs the scripted lift test). Episodes run as cells on
the benchmark's backends, so the labels do not depend on the worker count.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from contextlib import closing
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

from reflex_envs.benchmarking.backends import CELL_EPISODES, make_backend
from reflex_envs.benchmarking.episodes import make_policy
from reflex_envs.evaluation import Policy, run_episode
from reflex_envs.training.bc_data import LIFT, Demonstrations, from_episodes


@dataclass(frozen=True)
class RelabelJob:
    """One relabelled episode: ``learner`` acts, ``expert`` labels (policy specs)."""

    learner: str
    expert: str
    env: str
    env_kwargs: dict[str, Any]
    seed: int


@dataclass(frozen=True)
class RelabelledEpisode:
    """The learner's observations up to its lift request, the expert's action on each, and how
    the learner's episode ended."""

    seed: int
    observations: dict[str, np.ndarray]
    """Key -> (n + 1, *shape): n labelled observations and the next one (unlabelled)."""
    expert_actions: np.ndarray
    is_success: bool
    lifted: bool
    angle_at_lift_deg: float


class ShadowedLearner:
    """A policy that acts as ``learner`` while ``expert`` answers every observation it sees, in
    order, until the learner's lift request (the step of the request included): the answers are
    :attr:`labels`. Both are asked with no recurrent state, deterministically."""

    def __init__(self, learner: Policy, expert: Policy):
        self.learner, self.expert = learner, expert
        self.labels: list[np.ndarray] = []
        self.lifting = False

    def reset(self) -> None:
        for policy in (self.learner, self.expert):
            if hasattr(policy, "reset"):
                policy.reset()
        self.labels, self.lifting = [], False

    def predict(self, observation: Any, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, None]:  # fmt: skip
        if not self.lifting:
            label, _ = self.expert.predict(observation, None, episode_start, True)
            self.labels.append(np.asarray(label, dtype=np.float32))
        action, _ = self.learner.predict(observation, None, episode_start, True)
        self.lifting = self.lifting or bool(np.asarray(action)[LIFT] > 0.0)
        return action, None


def relabel_episode(job: RelabelJob) -> RelabelledEpisode:
    """Run ``job.learner`` with ``job.expert`` in shadow (see the module docstring)."""
    env = gym.make(job.env, **job.env_kwargs)
    shadow = ShadowedLearner(make_policy(job.learner), make_policy(job.expert))
    try:
        result = run_episode(env, shadow, seed=job.seed, record=True)
    finally:
        env.close()
    seen = result.observations[: len(shadow.labels) + 1]  # the labelled ones and the next
    info = result.final_info
    angle = info.get("grasp_angle_at_lift_deg")
    return RelabelledEpisode(
        job.seed,
        {k: np.stack([o[k] for o in seen]) for k in seen[0]},
        np.stack(shadow.labels),
        bool(info.get("is_success", False)),
        math.isfinite(float(info.get("time_to_lift_s", math.nan))),
        math.nan if angle is None else float(angle),
    )


def relabel_cell(jobs: Sequence[RelabelJob]) -> list[RelabelledEpisode]:
    """The backend task of relabelling: each job of the cell (:func:`relabel_episode`), with
    torch on one thread (the parallelism is in the workers; a learner's forward pass on several
    threads of the overloaded 2-core machine took 90 ms a step instead of 1 ms)."""
    import torch

    torch.set_num_threads(1)
    return [relabel_episode(job) for job in jobs]


def relabel(learner: str, expert: str, env_id: str, env_kwargs: dict[str, Any],
            seeds: Sequence[int], workers: int = 1, backend: str = "local",
            ) -> tuple[Demonstrations, list[RelabelledEpisode]]:  # fmt: skip
    """The learner's episodes on ``seeds``, labelled by the expert, in seed order."""
    jobs = [RelabelJob(learner, expert, env_id, dict(env_kwargs), s) for s in seeds]
    cells = [jobs[i : i + CELL_EPISODES] for i in range(0, len(jobs), CELL_EPISODES)]
    done: dict[int, list[RelabelledEpisode]] = {}
    with closing(make_backend(backend).run(cells, workers, task=relabel_cell)) as finished:
        for index, episodes in finished:
            done[index] = episodes
    episodes = [ep for i in range(len(cells)) for ep in done[i]]
    # every label counts: the expert's lift request and its answers after it (LIFTING mode)
    demos = from_episodes(((ep.observations, ep.expert_actions) for ep in episodes),
                          cut_at_lift=False)  # fmt: skip
    return demos, episodes


def summary(episodes: Sequence[RelabelledEpisode]) -> dict[str, Any]:
    """The learner's lift success and median angle at lift over the relabelled episodes."""
    angles = [e.angle_at_lift_deg for e in episodes if math.isfinite(e.angle_at_lift_deg)]
    return {
        "episodes": len(episodes),
        "first_seed": episodes[0].seed if episodes else None,
        "success_rate": float(np.mean([e.is_success for e in episodes])) if episodes else None,
        "lifted": int(sum(e.lifted for e in episodes)),
        "angle_at_lift_deg_median": float(np.median(angles)) if angles else None,
        "labelled_steps": int(sum(len(e.expert_actions) for e in episodes)),
        "expert_lift_labels": int(sum(np.count_nonzero(e.expert_actions[:, LIFT] > 0)
                                      for e in episodes)),  # fmt: skip
    }
