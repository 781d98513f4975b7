"""Loopback latency of the hardware path: a SimDriver server in another process, the env here."""

from __future__ import annotations

import multiprocessing
import time
from multiprocessing.connection import Connection
from typing import Any

import numpy as np

from reflex_envs.hardware.env import HardwareGraspEnv
from reflex_envs.hardware.errors import RobotConnectionError
from reflex_envs.hardware.server import RobotServer
from reflex_envs.hardware.sim_driver import SimDriver

_START_TIMEOUT_S = 60.0
"""Longest wait for the server process to import, build its scene and bind [s]."""


def _serve_sim(conn: Connection, tactile_noise: str, seed: int, lifetime_s: float) -> None:
    """Server process: a SimDriver on free loopback ports until told to stop (or lifetime_s)."""
    driver = SimDriver(tactile_noise=tactile_noise, seed=seed)
    try:
        with RobotServer(driver, port=0) as server:
            conn.send(server.endpoint)
            deadline = time.monotonic() + lifetime_s
            while time.monotonic() < deadline and not conn.poll(0.2):
                pass
    finally:
        driver.close()
        conn.close()


def _spin(stop: Any) -> None:
    """A busy process: one core's worth of pure-Python work until ``stop`` is set."""
    while not stop.is_set():
        sum(range(1000))


def measure_loopback_latency(
    seconds: float = 10.0, tactile_noise: str = "paper", seed: int = 0, busy_processes: int = 0
) -> dict[str, Any]:
    """State-to-command latency and missed cycles over loopback at the sensor rate (200 Hz).

    Starts a :class:`SimDriver` server in a separate process (as on a robot: no shared
    interpreter) on free 127.0.0.1 ports, connects a :class:`HardwareGraspEnv` and steps it with
    a zero policy for ``seconds`` [s] of wall time, resetting when an episode ends. Every step
    does what a deployment does: decode the state, build the observation (forward kinematics),
    send the command. ``busy_processes`` extra processes spin on the CPU meanwhile (the
    "loaded" condition: each wants a whole core).

    Returns:
        ``latency_p50_ms``, ``latency_p99_ms``, ``latency_max_ms``, ``latency_mean_ms``: measured
        by the server, from a state's publication to the arrival of the command answering it;
        ``cycles``: states streamed under fresh commands; ``missed_cycles`` and
        ``missed_share``: of those, states whose command arrived after the next state
        (server's count); ``client_missed_share``: states the env skipped per step received;
        ``late_share``: steps whose command missed the next sample; ``steps``, ``resets``,
        ``watchdog_holds``, ``overrun_cycles`` (server loop stalls), ``seconds``,
        ``busy_processes``.
    """
    if not seconds > 0:
        raise ValueError(f"seconds must be > 0, got {seconds!r}")
    if busy_processes < 0:
        raise ValueError(f"busy_processes must be >= 0, got {busy_processes!r}")
    context = multiprocessing.get_context("spawn")
    stop_busy = context.Event()
    busy = [
        context.Process(target=_spin, args=(stop_busy,), name="reflex-busy", daemon=True)
        for _ in range(busy_processes)
    ]
    ours, theirs = context.Pipe()
    process = context.Process(
        target=_serve_sim,
        args=(theirs, tactile_noise, seed, seconds + 600.0),
        name="reflex-sim-server",
        daemon=True,
    )
    process.start()
    try:
        if not ours.poll(_START_TIMEOUT_S):
            raise RobotConnectionError(f"sim server process did not start in {_START_TIMEOUT_S} s")
        env = HardwareGraspEnv(ours.recv(), max_episode_seconds=None)
        for spinner in busy:
            spinner.start()
        try:
            run = _step_for(env, seconds, seed)
            status = env.client.status()
        finally:
            env.close()
    finally:
        stop_busy.set()
        for spinner in busy:
            if spinner.is_alive() or spinner.exitcode is None and spinner.pid is not None:
                spinner.join(5.0)
            if spinner.is_alive():
                spinner.terminate()
                spinner.join(5.0)
        try:
            ours.send("stop")
        except OSError:  # the server process is already gone
            pass
        process.join(10.0)
        if process.is_alive():
            process.terminate()
            process.join(5.0)
    latency = status["latency_ms"]
    counters = status["counters"]
    cycles = counters.get("streaming_cycles", 0)
    return {
        "latency_p50_ms": latency.get("p50", float("nan")),
        "latency_p99_ms": latency.get("p99", float("nan")),
        "latency_max_ms": latency.get("max", float("nan")),
        "latency_mean_ms": latency.get("mean", float("nan")),
        "cycles": cycles,
        "missed_cycles": counters.get("missed_cycles", 0),
        "missed_share": counters.get("missed_cycles", 0) / max(cycles, 1),
        "client_missed_share": run["missed"] / max(run["steps"] + run["missed"], 1),
        "late_share": run["late"] / max(run["steps"], 1),
        "steps": run["steps"],
        "resets": run["resets"],
        "watchdog_holds": counters.get("watchdog_holds", 0),
        "overrun_cycles": counters.get("overrun_cycles", 0),
        "seconds": float(seconds),
        "busy_processes": busy_processes,
    }


def _step_for(env: HardwareGraspEnv, seconds: float, seed: int) -> dict[str, int]:
    """Zero-action steps for ``seconds`` [s] after clearing the server's statistics."""
    env.reset(seed=seed)
    env.client.status(clear_stats=True)
    action = np.zeros(env.action_space.shape, np.float32)
    run = {"steps": 0, "missed": 0, "late": 0, "resets": 0}
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        _, _, terminated, truncated, info = env.step(action)
        run["steps"] += 1
        run["missed"] += info["missed_cycles"]
        run["late"] += info["late"]
        if terminated or truncated:
            env.reset()
            run["resets"] += 1
    return run
