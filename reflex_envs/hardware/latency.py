"""Loopback latency of the hardware path: a SimDriver server in another process, the env here;
and, as the anchor for the same conditions, a bare pyzmq round trip with no protocol at all."""

from __future__ import annotations

import multiprocessing
import time
from collections.abc import Iterator
from contextlib import contextmanager
from multiprocessing.connection import Connection
from typing import Any

import numpy as np
import zmq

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


@contextmanager
def busy_processes_running(count: int) -> Iterator[None]:
    """``count`` processes spinning on the CPU while the block runs (stopped, joined after)."""
    if count < 0:
        raise ValueError(f"busy_processes must be >= 0, got {count!r}")
    context = multiprocessing.get_context("spawn")
    stop = context.Event()
    spinners = [
        context.Process(target=_spin, args=(stop,), name="reflex-busy", daemon=True)
        for _ in range(count)
    ]
    for spinner in spinners:
        spinner.start()
    try:
        yield
    finally:
        stop.set()
        for spinner in spinners:
            spinner.join(5.0)
            if spinner.is_alive():
                spinner.terminate()
                spinner.join(5.0)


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
    context = multiprocessing.get_context("spawn")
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
        try:
            with busy_processes_running(busy_processes):
                run = _step_for(env, seconds, seed)
            status = env.client.status()
        finally:
            env.close()
    finally:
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


def _echo_server(conn: Connection, rate_hz: float, count: int) -> None:
    """Bare pyzmq: publish a stamp at ``rate_hz``, record when each echo comes back [ns]."""
    context = zmq.Context()
    pub, pull = context.socket(zmq.PUB), context.socket(zmq.PULL)
    try:
        port = pub.bind_to_random_port("tcp://127.0.0.1")
        pull_port = pull.bind_to_random_port("tcp://127.0.0.1")
        conn.send((port, pull_port))
        conn.recv()  # the echo side is connected
        latencies, period_ns = [], round(1e9 / rate_hz)
        next_ns = time.monotonic_ns()
        for _ in range(count):
            next_ns += period_ns
            time.sleep(max(0, next_ns - time.monotonic_ns()) / 1e9)
            pub.send(time.monotonic_ns().to_bytes(8, "little"))
            if pull.poll(int(2 * period_ns / 1e6)):
                stamp = int.from_bytes(pull.recv(), "little")
                latencies.append(time.monotonic_ns() - stamp)
        conn.send(latencies)
    finally:
        pub.close(0)
        pull.close(0)
        context.term()


def measure_zmq_round_trip(
    seconds: float = 10.0, rate_hz: float = 200.0, busy_processes: int = 0
) -> dict[str, float]:
    """Bare pyzmq PUB -> SUB -> PUSH -> PULL over loopback between two processes at ``rate_hz``
    (no msgpack, no protocol, no observation): what the machine allows for the same hop as
    :func:`measure_loopback_latency`, with as many ``busy_processes``. Returns ``p50_ms``,
    ``p99_ms``, ``max_ms``, ``count``."""
    context = multiprocessing.get_context("spawn")
    ours, theirs = context.Pipe()
    count = max(1, round(seconds * rate_hz))
    process = context.Process(target=_echo_server, args=(theirs, rate_hz, count), daemon=True)
    process.start()
    zctx = zmq.Context()
    sub, push = zctx.socket(zmq.SUB), zctx.socket(zmq.PUSH)
    try:
        if not ours.poll(_START_TIMEOUT_S):
            raise RobotConnectionError("echo server process did not start")
        port, pull_port = ours.recv()
        sub.setsockopt(zmq.SUBSCRIBE, b"")
        sub.connect(f"tcp://127.0.0.1:{port}")
        push.connect(f"tcp://127.0.0.1:{pull_port}")
        time.sleep(0.3)  # let the subscription reach the publisher
        with busy_processes_running(busy_processes):
            ours.send("go")
            while not ours.poll(0):
                if sub.poll(100):
                    push.send(sub.recv())
        latencies = np.array(ours.recv(), dtype=np.float64) / 1e6
    finally:
        sub.close(0)
        push.close(0)
        zctx.term()
        process.join(10.0)
        if process.is_alive():
            process.terminate()
            process.join(5.0)
    if not len(latencies):
        return {"count": 0}
    p50, p99 = np.percentile(latencies, [50, 99])
    return {"p50_ms": float(p50), "p99_ms": float(p99), "max_ms": float(latencies.max()),
            "count": len(latencies)}  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    """``scripts/hardware_latency.py [--seconds S] [--busy N ...]``: the loopback
    path and the bare pyzmq anchor side by side, once per number of busy processes."""
    import argparse
    import os

    parser = argparse.ArgumentParser(description=main.__doc__)
    parser.add_argument("--seconds", type=float, default=10.0, help="per measurement [s]")
    parser.add_argument("--busy", type=int, nargs="+", default=[0, 1], help="busy processes")
    args = parser.parse_args(argv)
    print("| busy processes | load (1 min) | path | p50 [ms] | p99 [ms] | max [ms] | missed |")
    print("|---|---|---|---|---|---|---|")
    for busy in args.busy:
        path = measure_loopback_latency(args.seconds, busy_processes=busy)
        load = os.getloadavg()[0]
        print(
            f"| {busy} | {load:.1f} | loopback (SimDriver server, HardwareGraspEnv) | "
            f"{path['latency_p50_ms']:.2f} | {path['latency_p99_ms']:.2f} | "
            f"{path['latency_max_ms']:.2f} | {100 * path['missed_share']:.1f} % |",
            flush=True,
        )
        bare = measure_zmq_round_trip(args.seconds, busy_processes=busy)
        load = os.getloadavg()[0]
        print(
            f"| {busy} | {load:.1f} | bare pyzmq round trip | {bare['p50_ms']:.2f} | "
            f"{bare['p99_ms']:.2f} | {bare['max_ms']:.2f} | - |",
            flush=True,
        )
    return 0
