"""Where benchmark cells run: in this process, a local process pool, or Ray tasks.

A cell is a chunk of episodes sharing policy, env id and env kwargs (the regime). Each episode
builds its own env and policy from its job wherever it runs, and its seed comes from the job, so
a record never depends on the backend, the worker or the order in which cells finish. A backend
yields each cell's records as the cell finishes; Ctrl-C cancels the cells not yet finished and
still yields the ones that are.
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from itertools import islice
from multiprocessing import get_context
from typing import Any, Protocol

from reflex_envs.benchmarking.episodes import EpisodeJob, EpisodeRecord, run_job
from reflex_envs.benchmarking.results_file import jsonable
from reflex_envs.extras import require_extra

BACKENDS = ("local", "ray")
"""Backend names: ``local`` (this process, or a process pool), ``ray`` (Ray tasks)."""

CELL_EPISODES = 2
"""Episodes per cell at most: a cell is the unit of scheduling, retry and the results file
(a task costs about a millisecond against about a second per episode)."""

MAX_RETRIES = 3
"""Ray retries of a cell whose worker process dies (errors raised by an episode are not)."""

Cell = Sequence[EpisodeJob]
Finished = tuple[int, list[Any]]
"""A finished cell: its index and its task's results (records), in its jobs' order."""


class Backend(Protocol):
    """Runs cells with at most ``workers`` at a time, yielding each as it finishes.

    ``task`` maps a cell to its results (default :func:`run_cell`, the records); another task
    (a dataset's recorder, say) must be a picklable module-level function.
    """

    def run(
        self, cells: Sequence[Cell], workers: int, task: CellTask | None = None
    ) -> Iterator[Finished]: ...


def make_cells(jobs: Sequence[EpisodeJob], cell_episodes: int = CELL_EPISODES) -> list[list[int]]:
    """Indices of ``jobs`` grouped into cells: the same policy, env id and env kwargs, at most
    ``cell_episodes`` each, in first-seen order."""
    if cell_episodes < 1:
        raise ValueError(f"cell_episodes must be at least 1, got {cell_episodes}")
    groups: dict[tuple[str, str, str], list[int]] = {}
    for i, job in enumerate(jobs):
        key = (job.policy, job.env, repr(jsonable(job.env_kwargs)))
        groups.setdefault(key, []).append(i)
    return [
        group[start : start + cell_episodes]
        for group in groups.values()
        for start in range(0, len(group), cell_episodes)
    ]


def run_cell(jobs: Cell) -> list[EpisodeRecord]:
    """The records of one cell's episodes, each in a fresh env with a fresh policy."""
    return [run_job(job) for job in jobs]


CellTask = Callable[[Cell], list[Any]]
"""What a backend runs on each cell: :func:`run_cell` unless told otherwise."""


def available_cpus() -> int:
    """CPUs this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def cap_workers(workers: int, cpus: int, where: str) -> int:
    """``workers`` capped at ``cpus``, with a warning when it had to be: more workers than
    CPUs only adds processes that compete for the same cores."""
    if workers < 1:
        raise ValueError(f"workers must be at least 1, got {workers}")
    if workers > cpus:
        warnings.warn(
            f"{workers} workers asked for but {where} has {cpus} CPUs; using {cpus}",
            RuntimeWarning,
            stacklevel=3,
        )
        return cpus
    return workers


class LocalBackend:
    """Cells in this process (one worker) or in a pool of spawned processes."""

    def run(
        self, cells: Sequence[Cell], workers: int, task: CellTask | None = None
    ) -> Iterator[Finished]:
        task = task or run_cell
        workers = min(cap_workers(workers, available_cpus(), "this machine"), len(cells))
        if workers <= 1:
            for i, cell in enumerate(cells):
                yield i, task(cell)
            return
        context = get_context("spawn")  # no fork of a process holding MuJoCo/BLAS threads
        pool = ProcessPoolExecutor(max_workers=workers, mp_context=context)
        pending = {pool.submit(task, cell): i for i, cell in enumerate(cells)}
        try:
            while pending:
                done, _ = wait(pending, return_when=FIRST_COMPLETED)
                for future in done:
                    yield pending.pop(future), future.result()
        except KeyboardInterrupt:
            yield from _drain(pending)
            raise
        finally:
            pool.shutdown(wait=True, cancel_futures=True)


def _drain(pending: dict[Future, int]) -> Iterator[Finished]:
    """Cancel the cells not started, wait for the running ones; yield those that finished."""
    for future in pending:
        future.cancel()
    wait(pending)
    for future, i in pending.items():
        if not future.cancelled() and future.exception() is None:
            yield i, future.result()


class RayBackend:
    """Each cell one Ray task (``num_cpus=1``) on the instance at ``address``.

    ``address``: None joins the instance ``RAY_ADDRESS`` names, else starts a local one for the
    run (never a stale "latest" one a stopped ``ray start`` left behind); ``"auto"`` joins the
    running cluster of this node; ``HOST:PORT`` joins that one. An instance this process
    initialised already (``ray.init``) is used as it is and left running.
    """

    def __init__(self, address: str | None = None) -> None:
        self.address = address
        if address is None and "RAY_ADDRESS" not in os.environ:
            # The run's own instance stays on 127.0.0.1: Ray's single-machine mode, read when
            # ray is first imported (a process that imported ray already keeps its mode).
            os.environ.setdefault(RAY_SINGLE_MACHINE, "0")
        self._ray = import_ray()

    def run(
        self, cells: Sequence[Cell], workers: int, task: CellTask | None = None
    ) -> Iterator[Finished]:
        ray = self._ray
        started = not ray.is_initialized()
        if started:
            address = self.address or os.environ.get("RAY_ADDRESS") or "local"
            ray.init(address=address, include_dashboard=False)
        try:
            cpus = int(ray.cluster_resources().get("CPU", 1))
            workers = cap_workers(workers, cpus, "the Ray cluster")
            remote = ray.remote(num_cpus=1, max_retries=MAX_RETRIES)(task or run_cell)
            yield from _run_tasks(ray, remote, cells, workers)
        finally:
            if started:
                ray.shutdown()


def _run_tasks(ray: Any, task: Any, cells: Sequence[Cell], workers: int) -> Iterator[Finished]:
    """At most ``workers`` tasks in flight; each result yielded as its task finishes."""
    queue = iter(enumerate(cells))
    in_flight: dict[Any, int] = {}

    def submit(n: int) -> None:
        for i, cell in islice(queue, n):
            in_flight[task.remote(cell)] = i

    submit(workers)
    try:
        while in_flight:
            (ref,), _ = ray.wait(list(in_flight), num_returns=1)
            yield in_flight.pop(ref), ray.get(ref)
            submit(1)
    except KeyboardInterrupt:
        yield from _finished_tasks(ray, in_flight)
        raise
    finally:
        for ref in in_flight:
            ray.cancel(ref, force=True)


def _finished_tasks(ray: Any, in_flight: dict[Any, int]) -> Iterator[Finished]:
    """Take the tasks already finished out of ``in_flight``; yield those that succeeded."""
    if not in_flight:
        return
    for ref in ray.wait(list(in_flight), num_returns=len(in_flight), timeout=0)[0]:
        i = in_flight.pop(ref)
        try:
            records = ray.get(ref)
        except ray.exceptions.RayError:  # a failed cell: nothing to keep
            continue
        yield i, records


RAY_SINGLE_MACHINE = "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER"
"""Set to "0" before ray is imported, every port of a local instance binds 127.0.0.1."""


def import_ray() -> Any:
    """The ``ray`` module; :class:`MissingExtraError` naming the extra when it is not installed."""
    require_extra("ray", "ray", purpose="the ray backend")
    import ray

    return ray


def make_backend(name: str, ray_address: str | None = None) -> Backend:
    """The backend called ``name`` (one of :data:`BACKENDS`)."""
    if name == "local":
        if ray_address is not None:
            raise ValueError("a Ray address needs the ray backend")
        return LocalBackend()
    if name == "ray":
        return RayBackend(ray_address)
    raise ValueError(f"unknown backend {name!r}; valid: {', '.join(BACKENDS)}")
