"""Record episodes of any benchmark policy into a local Minari dataset, on any backend.

The episodes are the benchmark's (:func:`~reflex_envs.benchmarking.benchmark_jobs`: episode k
has seed ``seed + k``, a fresh env and a fresh policy), run in cells on a backend with
:func:`~reflex_envs.datasets.recording.record_cell` as the task; the parent process writes them
in episode order, so the dataset does not depend on the backend or the worker count.
"""

from __future__ import annotations

from collections.abc import Mapping
from contextlib import closing
from typing import Any

import gymnasium as gym
from tqdm import tqdm

from reflex_envs.benchmarking.backends import CELL_EPISODES, Backend, make_backend, make_cells
from reflex_envs.benchmarking.episodes import benchmark_jobs
from reflex_envs.datasets.recording import record_cell
from reflex_envs.datasets.writer import DatasetWriter, check_new_dataset, write_episodes


def record_dataset(
    policy: str,
    env_id: str,
    episodes: int,
    dataset_id: str,
    seed: int = 0,
    env_kwargs: Mapping[str, Any] | None = None,
    workers: int = 1,
    backend: str | Backend = "local",
    progress: bool = False,
    command: str | None = None,
) -> Any:
    """Record ``episodes`` episodes of ``policy`` (a benchmark spec) on ``env_id`` with
    ``env_kwargs`` into the new local Minari dataset ``dataset_id``; the loaded dataset.

    Bad input (unknown policy or env id, an existing dataset id, bad regime kwargs) raises
    before any episode runs; an interrupted or failed run leaves no partial dataset.
    """
    jobs = benchmark_jobs([policy], [env_id], episodes, seed, env_kwargs)
    check_new_dataset(dataset_id)
    engine = make_backend(backend) if isinstance(backend, str) else backend
    cells = make_cells(jobs, CELL_EPISODES)
    env = gym.make(env_id, **dict(env_kwargs or {}))  # fails on a bad regime
    try:
        writer = DatasetWriter(dataset_id, env, policy, seed, episodes, command)
    finally:
        env.close()
    bar = tqdm(total=episodes, desc="episodes", unit="ep", disable=not progress)
    try:
        with bar, closing(engine.run([[jobs[i] for i in c] for c in cells], workers,
                                     task=record_cell)) as done:  # fmt: skip
            write_episodes(writer, _counted(done, bar), cells)
        return writer.close()
    except BaseException:
        writer.discard()
        raise


def _counted(done, bar: tqdm):
    for cell, episodes in done:
        yield cell, episodes
        bar.update(len(episodes))
