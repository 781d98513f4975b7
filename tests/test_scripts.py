"""Every script answers --help, and the quick ones run end to end on a tiny budget."""

from __future__ import annotations

import json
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


def test_bench_speed_smoke(tmp_path: Path) -> None:
    out = tmp_path / "bench.json"
    done = _run(
        "scripts/bench_speed.py",
        "--steps",
        "300",
        "--calls",
        "300",
        "--grasp-steps",
        "50",
        "--resets",
        "2",
        "--policy-steps",
        "20",
        "--hardware-seconds",
        "2",
        "--json",
        str(out),
    )
    assert done.returncode == 0, done.stderr
    figures = json.loads(out.read_text())
    assert figures["antipodal_mixed_steps_per_s"] > 0
    assert figures["cfgd_field_us"]["median_us"] > 0
    assert figures["grasp_no_lift_steps_per_s"] > 0
    assert figures["qp_step_us"]["reflex_qp"]["median_us"] > 0
    assert figures["reflex_policy_predict_us"]["median_us"] > 0
    assert figures["hardware_loopback"]["latency_p50_ms"] > 0
