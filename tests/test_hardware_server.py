"""RobotServer safety and faults over real loopback sockets, with a kinematic driver.

Every server binds 127.0.0.1 on free ports; every wait is bounded.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator

import msgspec
import numpy as np
import pytest

from reflex_envs.hardware import (
    KinematicDriver,
    ProtocolError,
    RobotClient,
    RobotCommandError,
    RobotConnectionError,
    RobotServer,
)
from reflex_envs.hardware.probe import Probe, until
from reflex_envs.hardware.protocol import Codec, CommandMessage
from reflex_envs.hardware.wire import MAX_MESSAGE_BYTES


class RecordingDriver(KinematicDriver):
    """A kinematic robot that records when it was commanded and held, and can fail or stall."""

    def __init__(self) -> None:
        super().__init__()
        self.commands: list[tuple[float, np.ndarray]] = []
        self.holds: list[float] = []
        self.fail_reads = False
        self.reset_seconds = 0.0

    def command(self, qdot: np.ndarray, lift: bool) -> None:
        self.commands.append((time.monotonic(), qdot.copy()))
        super().command(qdot, lift)

    def hold(self) -> None:
        self.holds.append(time.monotonic())
        super().hold()

    def read_state(self):
        if self.fail_reads:
            raise RuntimeError("encoder bus timeout")
        return super().read_state()

    def reset(self, seed: int | None) -> dict:
        time.sleep(self.reset_seconds)
        super().reset(seed)
        return {"seed": seed}


@pytest.fixture
def driver() -> RecordingDriver:
    return RecordingDriver()


@pytest.fixture
def server(driver: RecordingDriver) -> Iterator[RobotServer]:
    with RobotServer(driver, port=0) as server:
        yield server


@pytest.fixture
def client(server: RobotServer) -> Iterator[RobotClient]:
    with RobotClient(server.endpoint, timeout_s=0.5) as client:
        client.hello()
        yield client


def _stream(client: RobotClient, qdot: np.ndarray, seconds: float) -> float:
    """Answer every state with ``qdot`` for ``seconds``; returns when the last was sent."""
    state = client.wait_state()
    end = time.monotonic() + seconds
    sent = time.monotonic()
    while time.monotonic() < end:
        client.send_command(qdot, state.seq)
        sent = time.monotonic()
        state = client.wait_state(state.seq)
    return sent


def _push(endpoint: str, frames: list[bytes], arrived: Callable[[], bool]) -> None:
    """Send raw frames to the command port from a separate peer, kept open until ``arrived()``
    (its sockets close with zero linger, which drops frames not yet on the wire)."""
    with Probe(endpoint) as peer:
        for frame in frames:
            assert peer.push(frame)
        assert until(arrived)


def _read_on(client: RobotClient, state) -> None:
    """Read states after ``state`` (those still queued first), at most 1000 (until an error)."""
    for _ in range(1000):
        state = client.wait_state(state.seq)


def test_binds_loopback_and_needs_a_key_elsewhere(driver: RecordingDriver) -> None:
    with RobotServer(driver, port=0) as server:
        assert server.endpoint.startswith("tcp://127.0.0.1:")
    with pytest.raises(ValueError, match="shared key"):
        RobotServer(driver, host="0.0.0.0", port=0)  # refused before anything is bound


def test_hello_reports_the_robot_and_version(client: RobotClient) -> None:
    info = client.server_info
    assert info["protocol"] == 2 and info["driver"] == "kinematic" and info["rate_hz"] == 200.0
    assert len(info["joints"]) == 15 and info["watchdog_s"] == 0.05
    state = client.wait_state()
    assert state.mode == "disabled" and state.holding
    assert client.wait_state(state.seq).seq > state.seq


def test_commands_are_clamped_to_velocity_and_position_limits(
    client: RobotClient, driver: RecordingDriver, server: RobotServer
) -> None:
    limits = driver.limits
    client.enable()
    _stream(client, 10 * limits.v_max, 0.05)
    np.testing.assert_allclose(driver.commands[-1][1], limits.v_max)
    # Drive joint 2 into its upper limit: the command is cut so that one period lands on it.
    driver.q[1] = limits.q_max[1] - 0.05
    target = np.zeros(15)
    target[1] = limits.v_max[1]
    _stream(client, target, 0.2)
    assert driver.q[1] == pytest.approx(limits.q_max[1])
    assert driver.commands[-1][1][1] == 0.0
    assert np.all(driver.q <= limits.q_max) and np.all(driver.q >= limits.q_min)
    assert client.status()["counters"]["commands_clamped"] > 10


def test_watchdog_holds_within_50_ms_of_the_last_fresh_command(
    client: RobotClient, driver: RecordingDriver
) -> None:
    client.enable()
    qdot = np.full(15, 0.1)
    _stream(client, qdot, 0.2)
    last_command = driver.commands[-1][0]
    assert until(lambda: driver.holds and driver.holds[-1] > last_command)
    delay = driver.holds[-1] - last_command
    assert 0.049 <= delay <= 0.065, delay
    state = client.wait_state()
    while not state.holding:
        state = client.wait_state(state.seq)
    np.testing.assert_array_equal(state.robot.qvel, 0.0)
    assert client.status()["counters"]["watchdog_holds"] == 1
    # Fresh commands move the robot again.
    _stream(client, qdot, 0.05)
    state = client.wait_state()
    assert not state.holding and state.robot.qvel[0] == pytest.approx(0.1)


def test_estop_holds_until_re_enabled(client: RobotClient, driver: RecordingDriver) -> None:
    client.enable()
    qdot = np.full(15, 0.2)
    _stream(client, qdot, 0.05)
    client.estop()
    state = client.wait_state()
    state = client.wait_state(state.seq)
    assert state.mode == "estop" and np.all(state.robot.qvel == 0.0)
    q_stopped = state.robot.qpos
    _stream(client, qdot, 0.1)  # ignored
    state = client.wait_state()
    np.testing.assert_array_equal(state.robot.qpos, q_stopped)
    for refused in (client.home, client.reset):
        with pytest.raises(RobotCommandError, match="e-stopped"):
            refused()
    status = client.status()
    assert status["mode"] == "estop" and status["counters"]["ignored_not_enabled"] > 5
    client.enable()
    _stream(client, qdot, 0.05)
    assert client.wait_state().robot.qvel[0] == pytest.approx(0.2)


def test_bad_messages_are_rejected_counted_and_survived(
    client: RobotClient, server: RobotServer
) -> None:
    client.enable()
    state = client.wait_state()
    codec = Codec()
    good = CommandMessage(server.session, client.client_id, 1, state.seq, np.zeros(15))
    wire = msgspec.structs.asdict(good.to_wire())

    def packed(**changes: object) -> bytes:
        return msgspec.msgpack.encode({**wire, **changes})

    frames = [
        b"\x00not msgpack",
        b"\x01" * (MAX_MESSAGE_BYTES + 100),
        packed(v=99),
        packed(qdot=[1.0] * 3),
        packed(qdot=[float("inf")] * 15),
        packed(qdot=[True] * 15),
        packed(qdot=["0.1"] * 15),
        packed(session="someone-else"),
        packed(client="intruder"),
    ]
    counted = server.counters
    _push(
        server.endpoint,
        frames,
        lambda: counted["rejected_wrong_session"] == 1 and counted["rejected_not_controller"] == 1,
    )
    # Stale by age: a command answering a state older than the watchdog.
    old = client.wait_state(state.seq + 12)
    client.send_command(np.zeros(15), state.seq)
    # Replayed: once command #1000 is applied, the client's lower numbers are not.
    fresh = client.wait_state(old.seq)
    newer = CommandMessage(server.session, client.client_id, 1000, fresh.seq, np.zeros(15))
    _push(server.endpoint, [codec.encode(newer)], lambda: server.counters["commands_accepted"] == 1)
    client.send_command(np.zeros(15), client.wait_state(fresh.seq).seq)
    with Probe(server.endpoint) as peer:
        reply = peer.send(b"\x92garbage")
        assert not reply.ok and reply.reason == "malformed" and reply.id == 0
        reply = peer.send(msgspec.msgpack.encode({"v": 1, "type": "request", "id": 1}))
        assert not reply.ok and "version" in reply.error
    counters = client.status()["counters"]
    assert counters["rejected_malformed"] == 6
    assert counters["rejected_oversized"] == 1
    assert counters["rejected_wrong_version"] == 2
    assert counters["rejected_wrong_session"] == 1
    assert counters["rejected_not_controller"] == 1
    assert counters["rejected_stale"] == 1
    assert counters["rejected_replayed"] == 1
    # Still serving: states flow and a new client's good commands are applied (this client's
    # seqs stay below the injected #1000 for the rest of the session: replays).
    with RobotClient(server.endpoint) as fresh:
        fresh.hello()
        fresh.enable()
        _stream(fresh, np.full(15, 0.1), 0.05)
        assert fresh.wait_state().robot.qvel[0] == pytest.approx(0.1)


def test_dead_server_raises_within_one_second(driver: RecordingDriver) -> None:
    server = RobotServer(driver, port=0).start()
    client = RobotClient(server.endpoint)
    try:
        client.hello()
        state = client.wait_state()
        server.close()
        for call, message in (
            (lambda: _read_on(client, state), "stopped or stalled"),
            (client.status, "no reply"),
            (client.enable, "no reply"),
        ):
            start = time.monotonic()
            with pytest.raises(RobotConnectionError, match=message):
                call()
            assert time.monotonic() - start < 1.0
    finally:
        client.close()
        server.close()


def test_restarted_server_is_detected(driver: RecordingDriver) -> None:
    first = RobotServer(driver, port=0).start()
    port = int(first.endpoint.rsplit(":", 1)[1])
    client = RobotClient(first.endpoint)
    try:
        client.hello()
        state = client.wait_state()
        first.close()
        with RobotServer(driver, port=port) as second:
            start = time.monotonic()
            with pytest.raises(RobotConnectionError, match="restarted"):
                _read_on(client, state)
            assert time.monotonic() - start < 1.0
            client.hello()  # adopts the new session
            assert client.session == second.session
            assert client.wait_state().session == second.session
    finally:
        client.close()
        first.close()


def test_shared_key_is_required_when_set(driver: RecordingDriver) -> None:
    with RobotServer(driver, port=0, key="lab-secret") as server:
        for key in (None, "wrong"):
            with RobotClient(server.endpoint, key=key) as intruder, pytest.raises(ProtocolError):
                intruder.hello()
        with RobotClient(server.endpoint, key="lab-secret") as client:
            assert client.hello()["keyed"]
            assert client.wait_state().mode == "disabled"
            assert client.status()["counters"]["rejected_bad_key"] == 2


def test_driver_failure_estops_and_is_reported(
    client: RobotClient, driver: RecordingDriver
) -> None:
    client.enable()
    driver.fail_reads = True
    assert until(lambda: client.status()["mode"] == "estop")
    status = client.status()
    assert "encoder bus timeout" in status["last_error"]
    driver.fail_reads = False
    client.enable()
    after = client.status()["seq"]  # states queued from before the failure are older
    assert client.wait_state(after_seq=after).mode == "enabled"


def test_reset_runs_in_the_background_and_estop_still_works(
    client: RobotClient, driver: RecordingDriver, server: RobotServer
) -> None:
    driver.reset_seconds = 0.3
    assert client.reset(seed=4) == {"seed": 4}
    assert client.episode == 1 and client.wait_state().episode == 1
    # During a slow reset: status answers (busy), e-stop is taken at once and stays latched.
    client._request("reset")
    assert client.status()["busy"]
    client.estop()
    assert until(lambda: not client.status()["busy"])
    assert client.status()["mode"] == "estop"
    with pytest.raises(RobotCommandError, match="busy|e-stopped"):
        client.home()


def test_a_new_hello_takes_control(client: RobotClient, server: RobotServer) -> None:
    client.enable()
    with RobotClient(server.endpoint) as other:
        other.hello()
        state = client.wait_state()
        client.send_command(np.zeros(15), state.seq)
        assert until(lambda: server.counters["rejected_not_controller"] == 1)
