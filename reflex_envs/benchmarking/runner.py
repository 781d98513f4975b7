"""Run a benchmark's episodes on a backend, keeping finished cells in a results file.

The single entry point is :func:`run_jobs`: any list of :class:`EpisodeJob` (a policies x envs
grid, a regime sweep, ...) goes in, its records come out in the jobs' order, the same whatever
the backend, the worker count and the cells already done in an earlier, resumed run.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from contextlib import closing
from pathlib import Path
from typing import Any

from tqdm import tqdm

from reflex_envs.benchmarking.backends import CELL_EPISODES, Backend, make_backend, make_cells
from reflex_envs.benchmarking.episodes import (
    EpisodeJob,
    EpisodeRecord,
    PolicySource,
    benchmark_jobs,
)
from reflex_envs.benchmarking.results_file import ResultsFile, job_key


class Interrupted(KeyboardInterrupt):
    """Ctrl-C stopped a benchmark; the cells finished by then are in ``results`` (if any)."""

    def __init__(self, done: int, total: int, results: Path | None) -> None:
        super().__init__(f"{done} of {total} episodes done")
        self.done, self.total, self.results = done, total, results


def run_jobs(
    jobs: Sequence[EpisodeJob],
    workers: int = 1,
    progress: bool = False,
    backend: str | Backend = "local",
    results: Path | None = None,
    resume: bool = False,
    cell_episodes: int = CELL_EPISODES,
) -> list[EpisodeRecord]:
    """Records of ``jobs``, in their order, run in cells of at most ``cell_episodes`` episodes
    with ``workers`` cells at a time on ``backend`` ("local", "ray" or a :class:`Backend`).

    ``results``: a JSON-lines file each finished cell is appended to (see
    :mod:`~reflex_envs.benchmarking.results_file`); written afresh, or with ``resume`` read
    first, and its episodes not run again. The progress bar counts finished episodes. Ctrl-C
    stops the run, keeping the finished cells, and raises :class:`Interrupted`.
    """
    engine = make_backend(backend) if isinstance(backend, str) else backend
    with ResultsFile(results, resume) as kept:
        keys = [job_key(job) for job in jobs]
        todo = [i for i, key in enumerate(keys) if key not in kept.records]
        cells = [[todo[i] for i in cell] for cell in make_cells([jobs[i] for i in todo],
                                                                 cell_episodes)]  # fmt: skip
        bar = tqdm(total=len(jobs), initial=len(jobs) - len(todo), desc="episodes", unit="ep",
                   disable=not progress)  # fmt: skip
        with bar, closing(engine.run([[jobs[i] for i in c] for c in cells], workers)) as done:
            try:
                for index, records in done:
                    kept.add([jobs[i] for i in cells[index]], records)
                    bar.update(len(records))
            except KeyboardInterrupt:
                finished = sum(key in kept.records for key in keys)
                raise Interrupted(finished, len(jobs), results) from None
        return [kept.records[key] for key in keys]


def run_benchmark(
    policies: Sequence[str] | Mapping[str, PolicySource],
    envs: Sequence[str],
    episodes: int,
    seed: int = 0,
    workers: int = 1,
    env_kwargs: Mapping[str, Any] | None = None,
    trace_episodes: int = 0,
    progress: bool = False,
    balance_sizes: bool = False,
    backend: str | Backend = "local",
) -> list[EpisodeRecord]:
    """Run every policy on every env for ``episodes`` seeds; records policy-major, seed-minor.

    ``policies``: specs (each its own label) or ``{label: spec or policy object}``.
    ``env_kwargs`` go to every ``gym.make``; the first ``trace_episodes`` episodes of each
    (policy, env) also record an :class:`AngleTrace`.
    """
    jobs = benchmark_jobs(policies, envs, episodes, seed, env_kwargs, trace_episodes, balance_sizes)
    return run_jobs(jobs, workers, progress, backend)
