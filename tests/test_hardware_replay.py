"""Replay protection, a displaced controller and command coalescing, over loopback sockets.

A :class:`Probe` records the exact frames a controller sent; sending them again (after an
e-stop, after a restart of the server with the same key) must have no effect. Every server binds
127.0.0.1 on free ports; every wait is bounded.
"""

from __future__ import annotations

import time
from collections.abc import Iterator

import numpy as np
import pytest

from reflex_envs.hardware import (
    HardwareGraspEnv,
    KinematicDriver,
    RobotConnectionError,
    RobotServer,
)
from reflex_envs.hardware.probe import Probe, until

KEY = "lab-secret"


class CountingDriver(KinematicDriver):
    """A kinematic robot that counts resets and records every command it was given."""

    def __init__(self) -> None:
        super().__init__()
        self.resets = 0
        self.commands: list[np.ndarray] = []

    def command(self, qdot: np.ndarray, lift: bool) -> None:
        self.commands.append(qdot.copy())
        super().command(qdot, lift)

    def reset(self, seed: int | None) -> dict:
        self.resets += 1
        return super().reset(seed)


@pytest.fixture
def driver() -> CountingDriver:
    return CountingDriver()


@pytest.fixture
def server(driver: CountingDriver) -> Iterator[RobotServer]:
    with RobotServer(driver, port=0, key=KEY) as server:
        yield server


def _recorded_session(endpoint: str, driver: CountingDriver) -> dict[str, bytes]:
    """A controller's hello, reset (finished), enable and a moving command, as sent."""
    frames: dict[str, bytes] = {}
    with Probe(endpoint, KEY) as controller:
        reply, frames["hello"] = controller.call("hello")
        assert reply.ok
        reply, frames["reset"] = controller.call("reset", {"seed": 3})
        assert reply.ok and until(lambda: controller.status().op_done == 1)
        reply, frames["enable"] = controller.call("enable")
        assert reply.ok
        state = controller.next_state()
        frames["command"] = controller.command_frame(np.full(15, 0.2), state.seq)
        assert controller.push(frames["command"])
        assert until(lambda: len(driver.commands) == 1)
    return frames


def test_recorded_requests_replayed_after_an_estop_have_no_effect(
    server: RobotServer, driver: CountingDriver
) -> None:
    frames = _recorded_session(server.endpoint, driver)
    with Probe(server.endpoint, KEY) as controller, Probe(server.endpoint, KEY) as operator:
        assert controller.call("hello")[0].ok  # the real controller now
        operator.session = operator.next_state().session
        assert operator.call("estop")[0].ok  # anyone may e-stop, without taking control
        for op in ("enable", "reset", "hello"):
            reply = operator.send(frames[op])
            assert not reply.ok and reply.reason == "replayed", op
            assert "replayed: request seq" in reply.error
        assert operator.push(frames["command"])
        assert until(lambda: server.counters["rejected_not_controller"] == 1)
        assert server.counters["rejected_replayed"] == 3
        assert operator.status().controller == controller.client  # not locked out
        assert (server.mode, driver.resets, len(driver.commands)) == ("estop", 1, 1)
        # States published before the e-stop may still be queued on a loaded machine.
        assert until(lambda: operator.next_state().mode == "estop")
        assert controller.call("enable")[0].ok  # the real controller carries on


def test_recorded_requests_replayed_after_a_restart_have_no_effect(
    driver: CountingDriver,
) -> None:
    first = RobotServer(driver, port=0, key=KEY).start()
    port = int(first.endpoint.rsplit(":", 1)[1])
    try:
        frames = _recorded_session(first.endpoint, driver)
    finally:
        first.close()
    with RobotServer(driver, port=port, key=KEY) as second, Probe(second.endpoint, KEY) as probe:
        assert second.session != first.session
        for op in ("hello", "reset", "enable"):
            reply = probe.send(frames[op])
            assert not reply.ok and reply.reason == "wrong_session", op
            assert reply.session == second.session
        assert probe.push(frames["command"])
        assert until(lambda: second.counters["rejected_wrong_session"] == 4)
        assert (second.mode, driver.resets, len(driver.commands)) == ("disabled", 1, 1)
        probe.session = second.session
        assert probe.status().controller == ""  # nobody took control


def test_a_hello_for_an_unknown_session_only_tells_the_session(server: RobotServer) -> None:
    with Probe(server.endpoint, KEY) as probe:
        reply = probe.send(probe.request_frame("hello", session=""))
        assert not reply.ok and reply.reason == "wrong_session" and reply.session == server.session
        assert server.counters["session_probes"] == 1 and "rejected_wrong_session" not in (
            server.counters
        )
        probe.session = reply.session
        assert probe.status().controller == ""


def test_a_displaced_env_truncates_within_one_watchdog_period(server: RobotServer) -> None:
    env = HardwareGraspEnv(server.endpoint, key=KEY)
    try:
        env.reset(seed=0)
        action = np.zeros(16, np.float32)
        *_, truncated, info = env.step(action)
        assert not truncated and "robot_error" not in info
        with Probe(server.endpoint, KEY) as intruder:
            assert intruder.call("hello")[0].ok
            taken = time.monotonic()
            for _ in range(20):
                *_, truncated, info = env.step(action)
                if truncated:
                    break
            elapsed = time.monotonic() - taken
        assert truncated and "was taken by client" in info["robot_error"]
        assert elapsed <= server.watchdog_s, elapsed
        with pytest.raises(RobotConnectionError, match="was taken by client"):
            env.step(action)
        env.reset(seed=0)  # hello takes control back
        assert not env.step(action)[3]
    finally:
        env.close()


def test_commands_faster_than_the_period_coalesce_latest_wins(
    server: RobotServer, driver: CountingDriver
) -> None:
    with Probe(server.endpoint, KEY) as controller:
        controller.call("hello")
        controller.call("enable")
        state = controller.next_state()
        burst = [np.full(15, 0.01 * (i + 1)) for i in range(6)]
        for qdot in burst:  # within one period
            controller.push(controller.command_frame(qdot, state.seq))
        controller.next_state(state.seq + 1)
        applied = driver.commands
        np.testing.assert_allclose(applied[-1], burst[-1])
        assert 1 <= len(applied) <= 2  # the first at once (when read alone), the newest after
        counters = server.counters
        assert counters["commands_coalesced"] == len(burst) - len(applied)
        assert "rejected_replayed" not in counters


def test_a_flood_costs_at_most_two_decoded_commands_per_cycle(
    server: RobotServer, driver: CountingDriver
) -> None:
    """2000 commands in bursts of 20 per ms (up to 20 kHz) from the controller: each cycle
    applies at most the first and the newest; every other one is coalesced (most unread)."""
    with Probe(server.endpoint, KEY) as controller:
        controller.call("hello")
        controller.call("enable")
        first = state = controller.next_state()
        zero = np.zeros(15)
        for _ in range(100):
            state = (controller.waiting_states() or [state])[-1]
            for _ in range(20):
                assert controller.push(controller.command_frame(zero, state.seq))
            time.sleep(0.001)
        last = controller.next_state(state.seq + 1)
        counters = server.counters
        cycles = last.seq - first.seq
        accepted, coalesced = counters["commands_accepted"], counters["commands_coalesced"]
        assert accepted <= 2 * cycles + 2 and len(driver.commands) <= 2 * cycles + 2
        assert accepted + coalesced + counters["rejected_stale"] == 2000


def test_an_estop_is_never_refused_for_its_session_or_seq(server: RobotServer) -> None:
    with Probe(server.endpoint, KEY) as operator:
        frame = operator.request_frame("estop", session="")
        for _ in range(2):  # the same frame twice: a replayed e-stop can only stop
            reply = operator.send(frame)
            assert reply.ok and reply.mode == "estop"
        assert server.counters["estops"] == 2 and "rejected_replayed" not in server.counters
