"""The benchmark's execution layer without Ray: cells, the results file, resume, Ctrl-C, caps."""

from __future__ import annotations

import json
import math
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from reflex_envs.benchmarking import EpisodeRecord, Interrupted, benchmark_jobs, run_jobs
from reflex_envs.benchmarking.backends import (
    LocalBackend,
    cap_workers,
    make_backend,
    make_cells,
)
from reflex_envs.benchmarking.episodes import AngleTrace
from reflex_envs.benchmarking.results_file import ResultsFile
from reflex_envs.extras import MissingExtraError
from reflex_envs.jobs import benchmark

ROOT = Path(__file__).resolve().parents[1]
ENV = "ReflexEnvs/GraspBox-v0"


class LiftAtOnce:
    """Asks for the lift test at the first step: a short, deterministic episode."""

    stop_at: int | None = None
    """Raise KeyboardInterrupt (a simulated Ctrl-C) at this reset, counted over every copy."""
    resets = 0

    def reset(self) -> None:
        LiftAtOnce.resets += 1
        if LiftAtOnce.resets == self.stop_at:
            raise KeyboardInterrupt

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        action = np.zeros(16, dtype=np.float32)
        action[15] = 1.0
        return action, state


def _jobs(episodes: int, policy: LiftAtOnce | None = None, **kwargs):
    return benchmark_jobs({"lift": policy or LiftAtOnce()}, [ENV], episodes, seed=5, **kwargs)


def _record(seed: int, trace: AngleTrace | None = None) -> EpisodeRecord:
    return EpisodeRecord(
        policy="p", env=ENV, seed=seed, object_family="box", object_size=2, is_success=False,
        lifted=False, angle_at_lift_deg=math.nan, measured_angle_at_lift_deg=math.nan,
        time_to_lift_s=math.nan, displacement_m=0.25, steps=3, outcome="time limit", trace=trace,
    )  # fmt: skip


def test_cells_group_policy_env_and_env_kwargs_in_chunks() -> None:
    jobs = benchmark_jobs(["vanilla", "cfgd"], [ENV], 5, balance_sizes=False)
    assert make_cells(jobs, 2) == [[0, 1], [2, 3], [4], [5, 6], [7, 8], [9]]
    balanced = benchmark_jobs(["vanilla"], [ENV], 6, balance_sizes=True)  # sizes=(k % 5,)
    assert make_cells(balanced, 5) == [[0, 5], [1], [2], [3], [4]]
    with pytest.raises(ValueError, match="cell_episodes"):
        make_cells(jobs, 0)


def test_results_file_round_trip_keeps_nan_and_traces(tmp_path: Path) -> None:
    trace = AngleTrace(np.array([0.0, 0.005]), np.array([math.nan, 3.5]), np.array([1.0, 2.0]),
                       np.array([False, True]))  # fmt: skip
    jobs = _jobs(2, trace_episodes=1)
    records = [_record(5, trace), _record(6)]
    path = tmp_path / "cells.jsonl"
    with ResultsFile(path) as kept:
        kept.add(jobs, records)
    (line,) = path.read_text().splitlines()
    assert json.loads(line)["episodes"][0]["record"]["angle_at_lift_deg"] is None
    back = list(ResultsFile(path, resume=True).records.values())
    assert back == records  # trace not compared by EpisodeRecord.__eq__
    assert math.isnan(back[0].angle_at_lift_deg) and back[1].trace is None
    np.testing.assert_array_equal(back[0].trace.true_angle_deg, trace.true_angle_deg)
    np.testing.assert_array_equal(back[0].trace.both_contact, trace.both_contact)


def test_results_file_drops_a_cut_line_and_names_a_bad_one(tmp_path: Path) -> None:
    path = tmp_path / "cells.jsonl"
    with ResultsFile(path) as kept:
        kept.add(_jobs(1), [_record(5)])
    whole = path.read_text()
    path.write_text(whole + whole[:40])  # a write cut short by a stop
    assert len(ResultsFile(path, resume=True).records) == 1
    assert path.read_text() == whole  # the next append starts on a fresh line
    path.write_text("not json\n" + whole)
    with pytest.raises(ValueError, match="line 1 is not a benchmark results line"):
        ResultsFile(path, resume=True)
    ResultsFile(path).close()  # without resume: written afresh
    assert path.read_text() == ""


def test_ctrl_c_keeps_finished_cells_and_resume_runs_only_the_rest(tmp_path: Path) -> None:
    path = tmp_path / "cells.jsonl"
    reference = run_jobs(_jobs(4), cell_episodes=1)
    LiftAtOnce.resets, LiftAtOnce.stop_at = 0, 3
    try:
        with pytest.raises(Interrupted) as stop:
            run_jobs(_jobs(4), results=path, cell_episodes=1)
    finally:
        LiftAtOnce.stop_at = None
    assert (stop.value.done, stop.value.total, stop.value.results) == (2, 4, path)
    assert len(path.read_text().splitlines()) == 2
    LiftAtOnce.resets = 0
    resumed = run_jobs(_jobs(4), results=path, resume=True, cell_episodes=1)
    assert LiftAtOnce.resets == 2  # the two episodes not in the file
    assert [r.metrics() for r in resumed] == [r.metrics() for r in reference]
    assert [r.seed for r in resumed] == [5, 6, 7, 8]


def test_workers_above_the_cpus_warn_and_are_capped() -> None:
    with pytest.warns(RuntimeWarning, match="64 workers asked for but this machine has 2 CPUs"):
        assert cap_workers(64, 2, "this machine") == 2
    assert cap_workers(2, 2, "this machine") == 2
    with pytest.raises(ValueError, match="at least 1"):
        cap_workers(0, 2, "this machine")
    with pytest.warns(RuntimeWarning, match="64 workers asked for"):
        (record,) = run_jobs(_jobs(1), workers=64, backend=LocalBackend())
    assert record.lifted


def test_backend_names_and_missing_ray(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    assert isinstance(make_backend("local"), LocalBackend)
    with pytest.raises(ValueError, match="unknown backend 'dask'; valid: local, ray"):
        make_backend("dask")
    with pytest.raises(ValueError, match="needs the ray backend"):
        make_backend("local", "auto")
    monkeypatch.setitem(sys.modules, "ray", None)  # as if Ray were not installed
    hint = re.escape('pip install "reflex-envs[ray]"')
    with pytest.raises(MissingExtraError, match=f"the ray backend needs the 'ray' extra.*{hint}"):
        make_backend("ray")
    with pytest.raises(SystemExit) as exit_:
        benchmark.main(["--smoke", "--backend", "ray"])
    assert exit_.value.code == 2
    assert re.search(f"--backend ray needs the 'ray' extra.*{hint}", capsys.readouterr().err)


def test_script_ctrl_c_keeps_cells_and_resume_finishes(tmp_path: Path) -> None:
    out = tmp_path / "bench.json"
    command = [sys.executable, "scripts/benchmark.py", "--policies", "vanilla", "--envs", ENV,
               "--episodes", "4", "--trace-episodes", "0", "--json", str(out)]  # fmt: skip
    cells = out.with_suffix(".jsonl")
    run = subprocess.Popen(command, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                           text=True)  # fmt: skip
    deadline = time.monotonic() + 60.0
    while not (cells.is_file() and cells.read_text()) and time.monotonic() < deadline:
        time.sleep(0.05)
    run.send_signal(signal.SIGINT)
    _, err = run.communicate(timeout=60)
    assert run.returncode == 130, err
    assert re.search(rf"interrupted: 2 of 4 episodes done, kept in {re.escape(str(cells))}", err)
    assert not out.exists() and len(cells.read_text().splitlines()) == 1
    done = subprocess.run([*command, "--resume", str(cells)], cwd=ROOT, capture_output=True,
                          text=True, timeout=120, check=False)  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert len(cells.read_text().splitlines()) == 2  # the first cell was not run again
    assert [e["seed"] for e in json.loads(out.read_text())["episodes"]] == [0, 1, 2, 3]
