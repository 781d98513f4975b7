"""The hardware scripts end to end on 127.0.0.1, and the loopback latency measurement."""

from __future__ import annotations

import json
import re
import select
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest

from reflex_envs.envs.grasp import GraspEnv
from reflex_envs.hardware import (
    KinematicDriver,
    RobotClient,
    RobotServer,
    SimDriver,
    measure_loopback_latency,
)
from reflex_envs.hardware.control import ERRORS
from reflex_envs.hardware.joint_table import documented_block, joint_table_markdown

ROOT = Path(__file__).resolve().parents[1]


def _run(*args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, *args], cwd=ROOT, capture_output=True, text=True, timeout=timeout
    )


def _read_line(proc: subprocess.Popen, pattern: str, timeout_s: float) -> re.Match:
    """The first stdout line matching ``pattern`` within ``timeout_s``."""
    deadline = time.monotonic() + timeout_s
    while (remaining := deadline - time.monotonic()) > 0:
        ready, _, _ = select.select([proc.stdout], [], [], remaining)
        if not ready:
            break
        line = proc.stdout.readline()
        if not line:
            break
        if match := re.search(pattern, line):
            return match
    raise AssertionError(f"no line matching {pattern!r} within {timeout_s} s")


@pytest.fixture(scope="module")
def sim_server() -> Iterator[RobotServer]:
    driver = SimDriver(tactile_noise="none")
    with RobotServer(driver, port=0) as server:
        yield server
    driver.close()


@contextmanager
def _sim_robot_server(*args: str) -> Iterator[tuple[subprocess.Popen, str]]:
    """scripts/sim_robot_server.py on 127.0.0.1, free ports, in a subprocess: (process,
    endpoint); terminated (killed if it lingers) on exit, whatever happened."""
    proc = subprocess.Popen(
        [sys.executable, "scripts/sim_robot_server.py", "--port", "0", "--duration", "120", *args],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        yield proc, _read_line(proc, r"tcp://127\.0\.0\.1:\d+", 60).group(0)
        proc.terminate()
        proc.wait(timeout=15)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=5)


def test_sim_robot_server_serves_until_terminated(tmp_path: Path) -> None:
    out = tmp_path / "status.json"
    args = ("--json", str(out), "--tactile-noise", "none", "--objects", "box", "--seed", "3")
    with _sim_robot_server(*args) as (proc, endpoint):
        with RobotClient(endpoint, timeout_s=1.0) as client:
            assert client.hello()["driver"] == "sim"
            expected = GraspEnv(objects="box", tactile_noise="none")
            expected.reset(seed=3)  # the server's --seed seeds its first episode
            assert client.reset() == {
                "object_family": "box",
                "object_size": expected.setup.size_index,
            }
    assert proc.returncode == 0, proc.stderr.read()
    assert "counters" in json.loads(out.read_text())


@pytest.mark.parametrize("key", [None, "lab-secret"], ids=["no-key", "keyed"])
def test_the_sim_server_passes_the_conformance_checker(key: str | None, tmp_path: Path) -> None:
    """scripts/check_robot_server.py against scripts/sim_robot_server.py, keyed and not. The
    timing limits get 50 ms of slack: this host is shared (the table shows the raw figures)."""
    keyed = ("--key", key) if key else ()
    with _sim_robot_server("--tactile-noise", "none", *keyed) as (proc, endpoint):
        out = tmp_path / "conformance.json"
        done = _run(
            "scripts/check_robot_server.py", "--endpoint", endpoint, *keyed,
            "--slack-ms", "50", "--json", str(out), timeout=120,
        )  # fmt: skip
    assert done.returncode == 0, done.stdout + done.stderr
    report = json.loads(out.read_text())
    assert report["passed"] and report["keyed"] == (key is not None)
    names = {c["name"]: c["passed"] for c in report["checks"]}
    assert len(names) == 21 and names["bad HMAC tag"] is (True if key else None)
    assert all(names[n] for n in ("replayed requests after e-stop", "10 kHz command flood"))
    assert proc.returncode == 0, proc.stderr.read()


def test_the_checker_says_when_no_server_answers() -> None:
    with RobotServer(KinematicDriver(), port=0) as server:  # ports that were free
        endpoint = server.endpoint
    done = _run("scripts/check_robot_server.py", "--endpoint", endpoint, "--timeout", "0.3")
    assert done.returncode == 2 and "no reply" in done.stdout


def test_the_checker_fails_a_server_with_another_key() -> None:
    with _sim_robot_server("--tactile-noise", "none", "--key", "theirs") as (_, endpoint):
        done = _run("scripts/check_robot_server.py", "--endpoint", endpoint, "--key", "ours")
    assert done.returncode == 1
    assert "handshake" in done.stdout and "FAIL" in done.stdout


def test_sim_robot_server_refuses_a_public_host_without_key() -> None:
    done = _run(
        "scripts/sim_robot_server.py", "--host", "0.0.0.0", "--port", "0", "--duration", "1"
    )
    assert done.returncode == 2
    assert "shared key" in done.stderr


def _deploy(server: RobotServer, policy: str, episodes: int, seed: int, out: Path) -> dict:
    """deploy_hardware.py against ``server`` (noise-free) beside Grasp-v0; its JSON."""
    done = _run(
        "scripts/deploy_hardware.py",
        "--endpoint", server.endpoint,
        "--policy", policy,
        "--episodes", str(episodes),
        "--seed", str(seed),
        "--compare-sim",
        "--tactile-noise", "none",
        "--json", str(out),
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    return json.loads(out.read_text())


def test_deploy_hardware_runs_a_scripted_policy_beside_grasp_v0(
    sim_server: RobotServer, tmp_path: Path
) -> None:
    results = _deploy(sim_server, "hold-lift", episodes=2, seed=4, out=tmp_path / "deploy.json")
    hardware, sim = results["hardware"]["episodes"], results["sim"]["episodes"]
    assert [e["seed"] for e in hardware] == [4, 5] == [e["seed"] for e in sim]
    for h, s in zip(hardware, sim, strict=True):
        assert h["terminated"] and s["terminated"]
        assert h["object_family"] == s["object_family"]
        assert h["time_to_lift_s"] == pytest.approx(s["time_to_lift_s"], abs=0.05)
    assert 0.0 <= results["agreement"] <= 1.0
    assert results["hardware"]["summary"]["missed_share"] < 0.5


def test_deploy_hardware_rejects_an_unknown_policy() -> None:
    done = _run("scripts/deploy_hardware.py", "--policy", "telepathy", "--episodes", "1")
    assert done.returncode == 2
    assert "unknown policy" in done.stderr and "hold-lift" in done.stderr


def test_measure_loopback_latency_reports_percentiles_and_misses() -> None:
    result = measure_loopback_latency(seconds=1.5)
    assert 0.0 < result["latency_p50_ms"] <= result["latency_p99_ms"] <= result["latency_max_ms"]
    assert result["cycles"] > 100 and result["steps"] > 100
    assert 0.0 <= result["missed_share"] <= 1.0 and 0.0 <= result["late_share"] <= 1.0


def test_deploy_hardware_runs_a_shipped_learned_policy(
    sim_server: RobotServer, tmp_path: Path
) -> None:
    results = _deploy(sim_server, "ppo_grasp", episodes=1, seed=10001, out=tmp_path / "d.json")
    (hardware,), (sim,) = results["hardware"]["episodes"], results["sim"]["episodes"]
    assert results["policy"] == "ppo_grasp"
    assert hardware["object_family"] == sim["object_family"] == "cylinder"
    assert hardware["terminated"] and sim["terminated"]  # both reached the lift test
    assert hardware["steps"] > 100


def test_the_docs_joint_table_is_the_mjcfs(tmp_path: Path) -> None:
    doc = (ROOT / "docs" / "hardware.md").read_text()
    assert documented_block(doc) == joint_table_markdown()
    drifted = tmp_path / "hardware.md"
    drifted.write_text(doc.replace("| 1.3900 |", "| 1.4000 |", 1))
    done = _run("scripts/hardware_joint_table.py", "--check", "--doc", str(drifted))
    assert done.returncode == 1 and "differs from the MJCF" in done.stderr


def test_the_docs_give_every_error_string_exactly() -> None:
    doc = (ROOT / "docs" / "hardware.md").read_text()
    fields = {"session": "{session}", "what": "request", "seq": "{seq}", "client": "{client}"}
    for reason, template in ERRORS.items():
        text = template.format(**fields, last="{last}", limit=1024)
        assert f"| `{reason}` | `{text}` |" in doc, reason
