"""Wire protocol: round trips, validation of every field, version, size and key checks; limits."""

from __future__ import annotations

import msgspec
import numpy as np
import pytest

from reflex_envs.hardware.driver import EpisodeOutcome, JointLimits, RobotState
from reflex_envs.hardware.errors import ProtocolError
from reflex_envs.hardware.protocol import Codec, CommandMessage, Reply, Request, StateMessage
from reflex_envs.hardware.safety import clamp_command
from reflex_envs.hardware.transport import Endpoints, is_loopback
from reflex_envs.hardware.wire import MAX_MESSAGE_BYTES, PROTOCOL_VERSION
from reflex_envs.sensors import TactileReading

RNG = np.random.default_rng(7)


def _state(outcome: EpisodeOutcome | None = None) -> StateMessage:
    reading = TactileReading(RNG.uniform(0, 1, 2), RNG.normal(size=(2, 3)), RNG.normal(size=(2, 3)))
    robot = RobotState(RNG.normal(size=15), RNG.normal(size=15), reading, 123, True, outcome)
    return StateMessage("s1", 4, "enabled", False, 2, 3, "c1", robot)


def _command(**changes: object) -> CommandMessage:
    fields = {"session": "s1", "client": "c1", "seq": 5, "state_seq": 4, "qdot": np.arange(15.0)}
    return CommandMessage(**{**fields, **changes})


def _raw(wire: dict) -> bytes:
    return msgspec.msgpack.encode(wire)


def _wire(message) -> dict:
    return msgspec.to_builtins(message.to_wire())


def _request(op: str, args: dict | None = None) -> Request:
    return Request(3, op, "s1", "c1", 7, args)


def test_state_round_trip_keeps_every_field() -> None:
    codec = Codec()
    for outcome in (None, EpisodeOutcome(True, False, {"is_success": True, "t": float("nan")})):
        sent = _state(outcome)
        got = codec.decode(codec.encode(sent), StateMessage)
        assert (got.session, got.seq, got.mode, got.holding, got.episode, got.cmd_state_seq) == (
            "s1", 4, "enabled", False, 2, 3,
        )  # fmt: skip
        assert got.controller == "c1"
        np.testing.assert_array_equal(got.robot.qpos, sent.robot.qpos)
        np.testing.assert_array_equal(got.robot.tactile.point, sent.robot.tactile.point)
        np.testing.assert_array_equal(got.robot.tactile.force, sent.robot.tactile.force)
        assert got.robot.stamp_ns == 123 and got.robot.lifting
        if outcome is None:
            assert got.robot.outcome is None
        else:
            assert got.robot.outcome.terminated and got.robot.outcome.metrics["is_success"]
            assert np.isnan(got.robot.outcome.metrics["t"])
    assert len(codec.encode(_state())) < 1000


def test_command_request_reply_round_trip() -> None:
    codec = Codec()
    command = codec.decode(codec.encode(_command(lift=True)), CommandMessage)
    np.testing.assert_array_equal(command.qdot, np.arange(15.0))
    assert command.lift and not command.hold
    request = codec.decode(codec.encode(_request("reset", {"seed": 9})), Request)
    assert (request.id, request.op, request.args) == (3, "reset", {"seed": 9})
    assert (request.session, request.client, request.seq) == ("s1", "c1", 7)
    assert codec.decode(codec.encode(_request("reset")), Request).args == {"seed": None}
    reply = Reply(3, "reset", False, "busy: x", "busy", "s1", "busy", 1, {})
    reply = codec.decode(codec.encode(reply), Reply)
    assert not reply.ok and reply.mode == "busy" and reply.reason == "busy"


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"qdot": [0.0] * 14}, r"length >= 15 - at `\$.qdot`"),
        ({"qdot": [0.0] * 16}, r"length <= 15"),
        ({"qdot": [float("nan")] * 15}, r"finite `float` \(not NaN or inf\) - at `\$.qdot\[0\]`"),
        ({"qdot": [0.0] * 14 + [float("-inf")]}, r"finite .* at `\$.qdot\[14\]`"),
        ({"qdot": "fast"}, "Expected `array`, got `str`"),
        ({"qdot": ["0.1"] * 15}, "Expected `float`, got `str`"),
        ({"qdot": [True] * 15}, "Expected `float`, got `bool`"),
        ({"qdot": [None] * 15}, "Expected `float`, got `None`"),
        ({"seq": -1}, r"`int` >= 1 - at `\$.seq`"),
        ({"seq": True}, "Expected `int`, got `bool`"),
        ({"seq": 1.0}, "Expected `int`, got `float`"),
        ({"seq": "1"}, "Expected `int`, got `str`"),
        ({"state_seq": 0}, r"`int` >= 1 - at `\$.state_seq`"),
        ({"lift": 1}, "Expected `bool`, got `int`"),
        ({"hold": None}, "Expected `bool`, got `None`"),
        ({"session": "x" * 100}, "length <= 64"),
        ({"client": ""}, "length >= 1"),
        ({"client": 3}, "Expected `str`, got `int`"),
        ({"speed": 1.0}, "unknown field `speed`"),
        ({"type": "state"}, "expected type"),
    ],
)
def test_malformed_command_fields_are_rejected(change: dict, message: str) -> None:
    wire = {**_wire(_command()), **change}
    with pytest.raises(ProtocolError, match=message) as error:
        Codec().decode(_raw(wire), CommandMessage)
    assert error.value.reason == "malformed"


def test_missing_field_garbage_and_non_map_are_malformed() -> None:
    wire = _wire(_command())
    del wire["hold"]
    with pytest.raises(ProtocolError, match="missing required field `hold`"):
        Codec().decode(_raw(wire), CommandMessage)
    for frame in (_raw(wire), b"\xc1garbage", _raw([1, 2, 3]), b"", _raw(wire) + b"\x00"):
        with pytest.raises(ProtocolError) as error:
            Codec().decode(frame, CommandMessage)
        assert error.value.reason == "malformed"


def test_wrong_version_and_oversized_frames_are_rejected() -> None:
    v = PROTOCOL_VERSION
    for version in (v + 1, v - 1, None, True, float(v), str(v)):
        wire = {**_wire(_command()), "v": version}
        with pytest.raises(ProtocolError, match="version") as error:
            Codec().decode(_raw(wire), CommandMessage)
        assert error.value.reason == "wrong_version"
    wire = _wire(_command())
    del wire["v"]
    with pytest.raises(ProtocolError, match="version"):
        Codec().decode(_raw(wire), CommandMessage)
    with pytest.raises(ProtocolError) as error:
        Codec().decode(b"\x00" * (MAX_MESSAGE_BYTES + 1), CommandMessage)
    assert error.value.reason == "oversized"


def test_request_arguments_are_checked() -> None:
    codec = Codec()
    bad = [
        (_request("launch"), "Invalid enum value 'launch'"),
        (_request("reset", {"seed": -3}), ">= 0"),
        (_request("reset", {"seed": True}), "got `bool`"),
        (_request("reset", {"speed": 1}), "unknown field `speed`"),
        (_request("enable", {"seed": 1}), "unknown field `seed`"),
        (_request("status", {"clear_stats": "yes"}), "Expected `bool`, got `str`"),
        (Request(1, "hello", "s1", "c1", 0), ">= 1"),
    ]
    for request, message in bad:
        with pytest.raises(ProtocolError, match=message):
            codec.decode(_raw(_wire(request)), Request)
    wire = _wire(_request("status"))
    del wire["args"]  # optional: every argument takes its default
    assert codec.decode(_raw(wire), Request).args == {"clear_stats": False}


def test_metrics_must_be_short_scalars() -> None:
    wire = _wire(_state(EpisodeOutcome(True, False, {"ok": True})))
    wire["outcome"]["metrics"] = {"trace": [1.0, 2.0]}
    with pytest.raises(ProtocolError, match="Expected `bool | int | float | str | null`"):
        Codec().decode(_raw(wire), StateMessage)


def test_shared_key_authenticates_every_frame() -> None:
    keyed, other, plain = Codec(b"secret"), Codec("other"), Codec()
    frame = keyed.encode(_command())
    assert keyed.decode(frame, CommandMessage).seq == 5
    tampered = bytearray(frame)
    tampered[10] ^= 1
    for codec, data in (
        (keyed, bytes(tampered)),
        (other, frame),
        (keyed, plain.encode(_command())),
    ):
        with pytest.raises(ProtocolError) as error:
            codec.decode(data, CommandMessage)
        assert error.value.reason == "bad_key"
    with pytest.raises(ProtocolError, match="shared key") as error:
        plain.decode(frame, CommandMessage)
    assert error.value.reason == "malformed"
    with pytest.raises(ValueError, match="empty"):
        Codec(b"")


def test_endpoints_and_loopback() -> None:
    e = Endpoints.parse("tcp://127.0.0.1:5555")
    assert (e.state, e.command, e.control) == (
        "tcp://127.0.0.1:5555",
        "tcp://127.0.0.1:5556",
        "tcp://127.0.0.1:5557",
    )
    for bad in ("127.0.0.1:5555", "tcp://127.0.0.1", "udp://127.0.0.1:5", "tcp://h:65535"):
        with pytest.raises(ValueError):
            Endpoints.parse(bad)
    assert is_loopback("127.0.0.1") and is_loopback("127.3.2.1") and is_loopback("::1")
    assert is_loopback("localhost")
    assert not is_loopback("0.0.0.0") and not is_loopback("192.168.1.2")
    assert not is_loopback("robot.lab")


def test_clamp_command_keeps_velocity_and_position_limits() -> None:
    limits = JointLimits(np.full(15, -1.0), np.full(15, 1.0), np.full(15, 2.0))
    dt = 0.005
    q = np.zeros(15)
    q[1] = 1.0 - 0.001  # 1 mrad from the upper limit: at most 0.2 rad/s outwards
    q[2] = 1.05  # beyond the limit: may only move back
    q[3] = -1.0  # at the lower limit
    qdot = np.full(15, 5.0)
    qdot[3] = -5.0
    out = clamp_command(qdot, q, limits, dt)
    assert out[0] == 2.0
    assert out[1] == pytest.approx(0.2)
    assert out[2] == 0.0 and out[3] == 0.0
    assert clamp_command(-qdot, q, limits, dt)[2] == -2.0
    assert np.all(np.abs(clamp_command(RNG.normal(0, 9, 15), q, limits, dt)) <= 2.0)
