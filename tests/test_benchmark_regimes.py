"""Benchmark plumbing of the regimes: CLI forms, sweeps, per-regime records and intervals."""

from __future__ import annotations

import argparse
import math
from dataclasses import replace

import pytest

import reflex_envs  # noqa: F401  (registers the environments)
from reflex_envs.benchmarking import format_table, results_json, summarize, sweep_jobs
from reflex_envs.benchmarking.regime_args import parse_regime_value, parse_sweep
from reflex_envs.benchmarking.summary import binomial_ci95
from tests.test_benchmark import _record, _run_script


def test_regime_values_and_sweeps_parse_and_reject_bad_forms() -> None:
    assert parse_regime_value("0.4") == 0.4
    assert parse_regime_value("0.3:0.6") == (0.3, 0.6)
    assert parse_sweep("friction=0.3,0.5") == ("friction", (0.3, 0.5))
    assert parse_sweep("mass-scale=0.5:1,2") == ("mass_scale", ((0.5, 1.0), 2.0))
    assert parse_sweep("disturbance=none,shake") == ("disturbance", ("none", "shake"))
    for bad in ("friction", "gravity=1,2", "friction=", "pregrasp_error=0:1"):
        with pytest.raises(argparse.ArgumentTypeError):
            parse_sweep(bad)
    with pytest.raises(argparse.ArgumentTypeError, match="LOW:HIGH"):
        parse_regime_value("slippery")


def test_sweep_jobs_cover_policy_env_value_seed_and_carry_the_regime() -> None:
    jobs = sweep_jobs(
        ["vanilla", "cfgd"], ["ReflexEnvs/Grasp-v0"], 3, "friction", (0.3, 0.6),
        seed=10, env_kwargs={"tactile_noise": "paper"}, balance_sizes=True,
    )  # fmt: skip
    assert len(jobs) == 2 * 2 * 3
    assert {(j.policy, j.regime["friction"], j.seed) for j in jobs} == {
        (p, f, s) for p in ("vanilla", "cfgd") for f in (0.3, 0.6) for s in (10, 11, 12)
    }
    assert all(j.env_kwargs["friction"] == j.regime["friction"] for j in jobs)
    assert all("sizes" in j.env_kwargs and "sizes" not in j.regime for j in jobs)
    with pytest.raises(ValueError, match="no values"):
        sweep_jobs(["cfgd"], ["ReflexEnvs/Grasp-v0"], 1, "friction", ())


def test_exact_binomial_interval() -> None:
    low, high = binomial_ci95(5, 10)
    assert low == pytest.approx(0.1871, abs=1e-4) and high == pytest.approx(0.8129, abs=1e-4)
    assert binomial_ci95(10, 10)[1] == 1.0 and binomial_ci95(0, 10)[0] == 0.0
    assert all(math.isnan(v) for v in binomial_ci95(0, 0))


def test_records_split_by_regime_and_report_the_outcome_fields() -> None:
    shake = {"friction": 0.4, "disturbance": "shake"}
    records = [
        replace(_record(), env_kwargs=shake, disturbance_survived=True, hold_slip_mm=0.2),
        replace(_record(success=False), env_kwargs=shake, disturbance_survived=False),
        replace(_record(), env_kwargs={"friction": 1.0, "disturbance": "none"}, hold_slip_mm=0.5),
    ]
    summaries = summarize(records)
    assert [s.env_kwargs["friction"] for s in summaries] == [0.4, 1.0]
    assert summaries[0].disturbance_success_rate == 0.5
    assert summaries[0].hold_slip_mm_median == 0.2  # successful lifts only
    assert math.isnan(summaries[1].disturbance_success_rate)
    document = results_json(records, {})
    first, second = document["records"]
    assert first["env_kwargs"] == shake and first["success_ci95"] == list(binomial_ci95(1, 2))
    assert "disturbance_success_rate" in first and "disturbance_success_rate" not in second
    assert "resisted_force_n_median" not in first
    table = format_table(summaries)
    assert "friction=0.4" in table and "friction=1.0" in table and "after dist." in table


def test_benchmark_script_rejects_a_bad_regime_before_running() -> None:
    done = _run_script("scripts/benchmark.py", "--smoke", "--sweep", "friction=0.5,-1")
    assert done.returncode == 2 and "friction must be a number in" in done.stderr


def test_registered_regime_reaches_the_records() -> None:
    jobs = sweep_jobs(["cfgd"], ["ReflexEnvs/GraspSlippery-v0"], 1, "mass_scale", (2.0,))
    assert jobs[0].regime == {"friction": 0.4, "disturbance": "shake", "mass_scale": 2.0}
    assert "friction" not in jobs[0].env_kwargs  # the id's own kwarg, not overridden


def test_plot_robustness_draws_one_line_per_policy(tmp_path) -> None:
    import json

    shake = {"friction": 0.4, "disturbance": "shake"}
    records = []
    for friction in (0.4, 1.0):
        for policy in ("p", "q"):
            kwargs = {**shake, "friction": friction}
            records.append(replace(_record(policy=policy), env_kwargs=kwargs,
                                   disturbance_survived=True))  # fmt: skip
    path = tmp_path / "sweep.json"
    path.write_text(json.dumps(results_json(records, {})))
    out = tmp_path / "curve.png"
    done = _run_script("scripts/plot_robustness.py", str(path), "--axis", "friction",
                       "--out", str(out))  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_range_regime_record_reads_back_equal_from_the_results_file() -> None:
    import json

    from reflex_envs.benchmarking.episodes import run_job
    from reflex_envs.benchmarking.results_file import cell_line, line_records

    jobs = sweep_jobs(["close25"], ["ReflexEnvs/GraspBox-v0"], 1, "friction", ((0.3, 0.6),))
    record = run_job(jobs[0])
    assert record.env_kwargs == {"objects": ["box"], "friction": [0.3, 0.6]}
    assert 0.3 <= record.friction <= 0.6
    (_, back), = line_records(json.loads(json.dumps(cell_line(jobs, [record]))))
    assert back == record


def test_plot_robustness_splits_panels_and_prints_the_rates(tmp_path) -> None:
    import json

    records = [replace(_record(policy=policy), env_kwargs={"pregrasp_error": error,
                                                           "disturbance": "shake"},
                       disturbance_survived=survived)
               for policy, survived in (("cfgd", True), ("vanilla", False))
               for error in (0.5, 2.0)]  # fmt: skip
    path = tmp_path / "sweep.json"
    path.write_text(json.dumps(results_json(records, {})))
    out = tmp_path / "curve.png"
    done = _run_script("scripts/plot_robustness.py", str(path), "--axis", "pregrasp_error",
                       "--out", str(out), "--split", "--table")  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    rows = [line for line in done.stdout.splitlines() if line.startswith("| 0.5 ")]
    assert [row.split(" | ")[1] for row in rows] == ["vanilla", "cfgd"]  # legend order
    assert "| 0 % (" in rows[0] and "| 100 % (" in rows[1]  # after the shake
    missing = _run_script("scripts/plot_robustness.py", str(path), "--axis", "friction",
                          "--out", str(out))  # fmt: skip
    assert missing.returncode != 0 and "friction" in missing.stderr
    default = _run_script("scripts/plot_robustness.py", str(path), "--axis", "friction",
                          "--default", "1", "--out", str(out), "--table")  # fmt: skip
    assert default.returncode == 0, default.stderr
    rows = [line for line in default.stdout.splitlines() if line.startswith("| 1 | ")]
    assert len(rows) == 4  # two policies x two pre-grasp errors, all at the default
