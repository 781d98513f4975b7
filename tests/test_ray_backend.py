"""The benchmark on Ray: the same records as one local worker, a killed worker, resume, the script.

One local Ray instance (2 CPUs, no dashboard, loopback only, a short temporary directory) serves
the whole module and is shut down after it.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from reflex_envs.benchmarking import EpisodeRecord, benchmark_jobs, run_jobs, sweep_jobs

ROOT = Path(__file__).resolve().parents[1]
GRID = benchmark_jobs(
    ["vanilla", "cfgd"], ["ReflexEnvs/GraspBox-v0", "ReflexEnvs/GraspEllipsoid-v0"], 2, seed=3,
    env_kwargs={"tactile_noise": "paper", "pregrasp_error": 1.0}, trace_episodes=1,
)  # fmt: skip
"""8 episodes: 2 policies x 2 envs x seeds 3, 4 (the first of each traced)."""


@pytest.fixture(scope="module")
def ray_instance() -> Iterator[str]:
    """A local Ray instance for this module, bound to 127.0.0.1; yields its address."""
    temp_dir = tempfile.mkdtemp(prefix="ray", dir="/tmp")  # socket paths must stay short
    with pytest.MonkeyPatch.context() as env:
        env.setenv("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER", "0")  # read once, when ray is imported:
        import ray  # single-machine mode, every port on the loopback interface

        ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, _temp_dir=temp_dir)
        try:
            address = ray.get_runtime_context().gcs_address
            assert address.startswith("127.0.0.1:")
            yield address
        finally:
            ray.shutdown()
            shutil.rmtree(temp_dir, ignore_errors=True)


@pytest.fixture(scope="module")
def reference() -> list[EpisodeRecord]:
    """The grid's records from one local worker."""
    return run_jobs(GRID, workers=1)


def _metrics(records: list[EpisodeRecord]) -> list[dict]:
    return [r.metrics() for r in records]


def _ray_workers_running(name: str) -> list[int]:
    """PIDs of this process's descendants that run the Ray task ``name`` now."""
    parents = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                parents[int(entry.name)] = int((entry / "stat").read_text().rsplit(")", 1)[1]
                                               .split()[1])  # fmt: skip
            except (OSError, IndexError, ValueError):
                continue
    me, out = os.getpid(), []
    for pid in parents:
        ancestor = parents[pid]
        while ancestor not in (me, 0, 1) and ancestor in parents:
            ancestor = parents[ancestor]
        try:
            title = Path(f"/proc/{pid}/cmdline").read_bytes()
        except OSError:
            continue
        if ancestor == me and title.startswith(f"ray::{name}".encode()):
            out.append(pid)
    return out


def test_ray_two_workers_give_the_records_of_one_local_worker(
    ray_instance: str, reference: list[EpisodeRecord]
) -> None:
    records = run_jobs(GRID, workers=2, backend="ray", cell_episodes=1)
    assert _metrics(records) == _metrics(reference)
    assert [r.seed for r in records] == [3, 4] * 4
    assert records[0].trace is not None and records[1].trace is None
    assert list(records[0].trace.true_angle_deg) == pytest.approx(
        list(reference[0].trace.true_angle_deg), nan_ok=True, abs=0.0
    )


def test_a_killed_worker_is_retried_and_the_grid_completes(
    ray_instance: str, reference: list[EpisodeRecord], tmp_path: Path
) -> None:
    killed: list[int] = []

    def kill_one_worker() -> None:
        deadline = time.monotonic() + 60.0
        while not killed and time.monotonic() < deadline:
            busy = _ray_workers_running("run_cell")
            if busy:
                os.kill(busy[0], signal.SIGKILL)
                killed.append(busy[0])
            time.sleep(0.05)

    killer = threading.Thread(target=kill_one_worker, daemon=True)
    killer.start()
    path = tmp_path / "cells.jsonl"
    records = run_jobs(GRID, workers=2, backend="ray", results=path, cell_episodes=2)
    killer.join()
    assert killed, "no busy Ray worker was found to kill"
    assert _metrics(records) == _metrics(reference)
    lines = [json.loads(line) for line in path.read_text().splitlines()]
    assert sorted(len(line["episodes"]) for line in lines) == [2, 2, 2, 2]  # each cell once


def test_resume_on_ray_runs_only_the_cells_missing(
    ray_instance: str, reference: list[EpisodeRecord], tmp_path: Path
) -> None:
    path = tmp_path / "cells.jsonl"
    run_jobs(GRID[:3], results=path, cell_episodes=2)  # a sweep stopped after 3 episodes
    assert len(path.read_text().splitlines()) == 2
    records = run_jobs(GRID, workers=2, backend="ray", results=path, resume=True, cell_episodes=2)
    assert _metrics(records) == _metrics(reference)
    lines = [json.loads(line) for line in path.read_text().splitlines()]
    seeds = [(e["job"]["policy"], e["job"]["env"], e["job"]["seed"]) for line in lines
             for e in line["episodes"]]  # fmt: skip
    assert len(lines) == 5 and len(seeds) == len(set(seeds)) == len(GRID)


def test_a_regime_sweep_gives_the_same_records_on_ray_as_one_local_worker(
    ray_instance: str,
) -> None:
    """--sweep jobs carry their regime: each value's records come back with its env kwargs,
    the same on Ray as in one local process."""
    sweep = sweep_jobs(["vanilla"], ["ReflexEnvs/GraspBox-v0"], 2, "friction", (0.3, 1.0),
                       seed=3, env_kwargs={"tactile_noise": "paper"})  # fmt: skip
    local = run_jobs(sweep, workers=1)
    ray_records = run_jobs(sweep, workers=2, backend="ray", cell_episodes=1)
    assert _metrics(ray_records) == _metrics(local)
    assert [r.env_kwargs["friction"] for r in ray_records] == [0.3, 0.3, 1.0, 1.0]


def test_workers_above_the_cluster_cpus_warn(ray_instance: str) -> None:
    with pytest.warns(RuntimeWarning, match="64 workers asked for but the Ray cluster has 2 CPUs"):
        (record,) = run_jobs(GRID[:1], workers=64, backend="ray")
    assert record.seed == 3


def test_benchmark_script_on_ray_joins_the_instance(ray_instance: str, tmp_path: Path) -> None:
    grid = ["--policies", "vanilla", "--envs", "ReflexEnvs/GraspBox-v0", "--episodes", "2",
            "--seed", "3", "--trace-episodes", "1"]  # fmt: skip
    runs = {}
    for name, engine in (("local", []), ("ray", ["--ray-address", ray_instance])):
        out = tmp_path / f"{name}.json"
        done = subprocess.run(
            [sys.executable, "scripts/benchmark.py", *grid, "--backend", name, "--workers", "2",
             *engine, "--json", str(out)],
            cwd=ROOT, capture_output=True, text=True, timeout=120, check=False,
        )  # fmt: skip
        assert done.returncode == 0, done.stderr
        assert f"({name}, 2 worker(s))" in done.stdout
        runs[name] = json.loads(out.read_text())
        assert len(out.with_suffix(".jsonl").read_text().splitlines()) == 1
    assert runs["ray"] == runs["local"]
