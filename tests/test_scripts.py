"""Every script answers --help, and the quick ones run end to end on a tiny budget."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SCRIPTS = sorted((ROOT / "scripts").glob("*.py"))


def _run(*args: str, cwd: Path = ROOT) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, *args], cwd=cwd, capture_output=True, text=True, timeout=300, check=False
    )


@pytest.mark.parametrize("script", SCRIPTS, ids=[s.name for s in SCRIPTS])
def test_help(script: Path) -> None:
    done = _run(str(script), "--help")
    assert done.returncode == 0, done.stderr
    assert "usage:" in done.stdout


def test_reproduce_table1_smoke(tmp_path: Path) -> None:
    out = tmp_path / "table1.json"
    done = _run("scripts/reproduce_table1.py", "--trials", "3", "--json", str(out))
    assert done.returncode == 0, done.stderr
    assert "CFGD" in done.stdout and "Superquadric" in done.stdout
    rates = json.loads(out.read_text())
    assert set(rates) == {"ellipsoid", "superquadric", "torus"}
    for shape in rates.values():
        assert set(shape) == {"pgd", "cfgd"}
        assert all(0.0 <= r <= 1.0 for r in shape.values())
        assert shape["cfgd"] == 1.0  # CFGD converges on these seeds


@pytest.mark.slow
def test_reproduce_table1_plots_and_workers(tmp_path: Path) -> None:
    done = _run(
        "scripts/reproduce_table1.py",
        "--trials",
        "2",
        "--shapes",
        "torus",
        "--workers",
        "2",
        "--plots",
        str(tmp_path),
    )
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "fig6_pgd_vs_cfgd.png").stat().st_size > 10_000


def test_reproduce_table1_rejects_bad_arguments() -> None:
    done = _run("scripts/reproduce_table1.py", "--shapes", "cube")
    assert done.returncode != 0 and "unknown shapes ['cube']" in done.stderr


BENCH_DENOMINATORS = {
    "pusher_step_us": None,
    "mj_step_us": None,
    "grasp_floor_us": "mj_step_us",
    "grasp_step_no_lift_us": "grasp_floor_us",
    "grasp_lift_floor_us": "mj_step_us",
    "grasp_lift_step_us": "grasp_lift_floor_us",
    "grasp_random_step_us": "pusher_step_us",
    "antipodal_mixed_step_us": "pusher_step_us",
    "mj_step_reflex_us": "mj_step_us",
    "reflex_predict_median_us": "mj_step_us",
    "reflex_predict_p99_us": "mj_step_us",
    "mink_median_us": None,
    "reflex_qp_median_us": "mink_median_us",
    "solver_shipped_us": None,
    "solver_cone=pyramidal_us": "solver_shipped_us",
    "grasp_two_envs_in_turn_step_us": None,
    "grasp_async2_step_us": "grasp_two_envs_in_turn_step_us",
    "grasp_sync2_step_us": "grasp_two_envs_in_turn_step_us",
    "grasp_async2_worker_step_us": "grasp_env_step_here_us",
    "pipe_round_trip_us": "grasp_env_step_here_us",
    "grasp_async2_vec_step_us": "grasp_env_step_here_us",
    "grasp_async1_step_us": "grasp_two_envs_in_turn_step_us",
    "grasp_async2_slowest_us": "grasp_async2_vec_step_us",
    "solver_noslip_iterations=0_us": "solver_shipped_us",
    "recipe_stack_step_us": None,
    "train_dummy_step_us": "recipe_stack_step_us",
    "train_subproc_step_us": "train_dummy_step_us",
    "control_period_ms": None,
    "hardware_p99_ms": "control_period_ms",
}
"""What bench_speed must report, and what each figure is read against."""


def test_bench_speed_reports_every_figure_beside_its_denominator(tmp_path: Path) -> None:
    out = tmp_path / "bench.json"
    done = _run(
        "scripts/bench_speed.py",
        *("--steps", "200", "--calls", "200", "--grasp-steps", "40", "--lift-episodes", "1"),
        *("--resets", "2", "--policy-steps", "20", "--qp-calls", "100", "--vector-steps", "20"),
        *("--hardware-seconds", "1", "--train-timesteps", "2048", "--json", str(out)),
    )
    assert done.returncode == 0, done.stderr
    output = done.stdout + done.stderr
    assert "PIQP is setting" not in output and "infinity" not in output  # piqp's warnings
    results = json.loads(out.read_text())
    figures = results["figures"]
    missing = sorted(set(BENCH_DENOMINATORS) - set(figures))
    assert not missing, f"bench_speed lacks {missing}"
    assert not {"grasp_single_env_step_us", "train_step_us"} & set(figures)  # renamed keys
    for key, figure in figures.items():
        assert math.isfinite(figure["value"]) and figure["value"] > 0, key
        denominator = figure["denominator"]
        assert denominator == BENCH_DENOMINATORS.get(key, denominator), key
        if denominator is None:
            assert figure["ratio"] is None, key
        else:
            expected = figure["value"] / figures[denominator]["value"]
            assert figure["ratio"] == pytest.approx(expected, rel=1e-12), key
        # printed on one line: the value, then the denominator's label and value
        lines = done.stdout.splitlines()
        rows = [line for line in lines if line.strip().startswith(figure["label"] + "  ")]
        assert len(rows) == 1, figure["label"]
        if denominator is not None:
            assert figures[denominator]["label"] in rows[0] and f"{figure['ratio']:.2f}x" in rows[0]
    assert set(results["targets"]) <= set(figures)
    assert all(math.isfinite(v) for v in results["checks"].values())
    assert results["checks"]["train_dummy_subproc_same_parameters"] == 1.0  # one model
    assert results["checks"]["train_dummy_subproc_same_normalizer"] == 1.0


def test_bench_speed_figures_reject_missing_denominators_and_non_finite_values() -> None:
    from reflex_envs.benchmarking.speed import Figures

    figures = Figures()
    figures.add("floor", "floor", 100.0, "us")
    figures.add("step", "step", 150.0, "us", "floor")
    assert figures.items["step"].ratio == 1.5
    with pytest.raises(ValueError, match="no figure 'mink' to divide by"):
        figures.add("qp", "qp", 50.0, "us", "mink")
    for bad in (float("nan"), float("inf"), 0.0):
        with pytest.raises(ValueError, match="must be finite and > 0"):
            figures.add("bad", "bad", bad, "us", "floor")
