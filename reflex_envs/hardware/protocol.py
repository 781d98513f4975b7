"""The wire protocol: the four message types, their msgpack encoding, strict decoding, version.

Every message is one ZeroMQ frame: a msgpack map with ``"v"`` (:data:`PROTOCOL_VERSION`) and
``"type"``, followed, when a shared key is set, by a 32-byte HMAC-SHA256 tag of the map's bytes.
Arrays travel as (nested) msgpack arrays of floats in :data:`~reflex_envs.sim.robot.JOINTS`
order; units rad, rad/s, m, N; tactile rows in each fingertip's own frame. The schema is the
strict msgspec structs of :mod:`~reflex_envs.hardware.wire`; docs/hardware.md is the
specification, and :class:`Codec` raises :class:`ProtocolError` on anything it does not allow.
"""

from __future__ import annotations

import hashlib
import hmac
import re
from dataclasses import dataclass
from typing import Any, ClassVar, TypeVar

import msgspec
import numpy as np
from msgspec import Struct

from reflex_envs.hardware.driver import EpisodeOutcome, RobotState
from reflex_envs.hardware.errors import ProtocolError
from reflex_envs.hardware.wire import (
    MAC_BYTES,
    MAX_MESSAGE_BYTES,
    OP_ARGS,
    PROTOCOL_VERSION,
    CommandWire,
    NoArgs,
    OutcomeWire,
    ReplyWire,
    RequestWire,
    StateWire,
    TactileWire,
    WireStruct,
)
from reflex_envs.sensors import TactileReading


# ---------------------------------------------------------------------------- messages
@dataclass(frozen=True)
class StateMessage:
    """Server -> clients at the state rate: one robot sample plus the server's view.

    ``seq`` increases by one per state (1 is the first); ``cmd_state_seq`` is the ``state_seq``
    of the last command applied before the sample (0: none), so a client can tell whether its
    command made the cycle; ``episode`` counts completed resets; ``controller`` is the client id
    of the client in control ("" before the first hello).
    """

    TYPE: ClassVar[str] = "state"
    WIRE: ClassVar[type[WireStruct]] = StateWire
    session: str
    seq: int
    mode: str
    holding: bool
    episode: int
    cmd_state_seq: int
    controller: str
    robot: RobotState

    def to_wire(self) -> StateWire:
        r = self.robot
        outcome = None
        if r.outcome is not None:
            o = r.outcome
            outcome = OutcomeWire(terminated=o.terminated, truncated=o.truncated, metrics=o.metrics)
        tactile = TactileWire(
            prob=r.tactile.prob.tolist(),
            point=r.tactile.point.tolist(),
            force=r.tactile.force.tolist(),
        )
        return StateWire(
            session=self.session,
            seq=self.seq,
            stamp_ns=r.stamp_ns,
            qpos=r.qpos.tolist(),
            qvel=r.qvel.tolist(),
            tactile=tactile,
            mode=self.mode,
            holding=self.holding,
            lifting=r.lifting,
            episode=self.episode,
            cmd_state_seq=self.cmd_state_seq,
            controller=self.controller,
            outcome=outcome,
        )

    @classmethod
    def from_wire(cls, w: StateWire) -> StateMessage:
        t = w.tactile
        reading = TactileReading(np.array(t.prob), np.array(t.point), np.array(t.force))
        outcome = None
        if w.outcome is not None:
            o = w.outcome
            outcome = EpisodeOutcome(o.terminated, o.truncated, dict(o.metrics))
        robot = RobotState(
            np.array(w.qpos), np.array(w.qvel), reading, w.stamp_ns, w.lifting, outcome
        )
        return cls(
            w.session, w.seq, w.mode, w.holding, w.episode, w.cmd_state_seq, w.controller, robot
        )


@dataclass(frozen=True)
class CommandMessage:
    """Client -> server, once per state: joint velocities ``qdot`` [rad/s] (15,) and flags.

    ``session`` is the server's (from a reply or a state); ``client`` the sender's id (the one
    its hello used); ``seq`` increases strictly per command of this client; ``state_seq`` is the
    newest state the client had seen (the server rejects it as stale when that state is older
    than the watchdog). ``hold`` asks the server to hold instead of moving; ``lift`` asks the
    driver for the lift test.
    """

    TYPE: ClassVar[str] = "command"
    WIRE: ClassVar[type[WireStruct]] = CommandWire
    session: str
    client: str
    seq: int
    state_seq: int
    qdot: np.ndarray
    lift: bool = False
    hold: bool = False

    def to_wire(self) -> CommandWire:
        return CommandWire(
            session=self.session,
            client=self.client,
            seq=self.seq,
            state_seq=self.state_seq,
            qdot=self.qdot.tolist(),
            lift=self.lift,
            hold=self.hold,
        )

    @classmethod
    def from_wire(cls, w: CommandWire) -> CommandMessage:
        return cls(w.session, w.client, w.seq, w.state_seq, np.array(w.qdot), w.lift, w.hold)


@dataclass(frozen=True)
class Request:
    """Client -> server on the control channel: ``op`` (:data:`OPS`) with its ``args`` (reset:
    ``seed``; status: ``clear_stats``), bound to the server ``session`` ("" when not yet known:
    the reply says which) and to the sender: ``client`` id and ``seq``, strictly increasing per
    client and session. ``id`` is echoed in the reply."""

    TYPE: ClassVar[str] = "request"
    WIRE: ClassVar[type[WireStruct]] = RequestWire
    id: int
    op: str
    session: str
    client: str
    seq: int
    args: dict[str, Any] | None = None

    def to_wire(self) -> RequestWire:
        return RequestWire(
            id=self.id,
            op=self.op,
            args=self.args or {},
            session=self.session,
            client=self.client,
            seq=self.seq,
        )

    @classmethod
    def from_wire(cls, w: RequestWire) -> Request:
        kind = OP_ARGS.get(w.op, NoArgs)
        try:
            args = msgspec.convert(w.args, kind, strict=True)
        except msgspec.ValidationError as exc:
            raise _malformed("request", f"arguments of {w.op!r}: {exc}") from None
        values = {name: getattr(args, name) for name in kind.__struct_fields__}
        return cls(w.id, w.op, w.session, w.client, w.seq, values)


@dataclass(frozen=True)
class Reply:
    """Server -> client, one per request: ``ok``, or an ``error`` with its ``reason`` code; the
    server's ``session``, ``mode`` and ``episode``; op-specific ``data`` (docs/hardware.md).
    ``id`` echoes the request's (0 and ``op`` "" when the request could not be read)."""

    TYPE: ClassVar[str] = "reply"
    WIRE: ClassVar[type[WireStruct]] = ReplyWire
    id: int
    op: str
    ok: bool
    error: str | None
    reason: str | None
    session: str
    mode: str
    episode: int
    data: dict[str, Any]

    def to_wire(self) -> ReplyWire:
        return ReplyWire(
            id=self.id,
            op=self.op,
            ok=self.ok,
            error=self.error,
            reason=self.reason,
            session=self.session,
            mode=self.mode,
            episode=self.episode,
            data=self.data,
        )

    @classmethod
    def from_wire(cls, w: ReplyWire) -> Reply:
        return cls(w.id, w.op, w.ok, w.error, w.reason, w.session, w.mode, w.episode, w.data)


Message = StateMessage | CommandMessage | Request | Reply
M = TypeVar("M", StateMessage, CommandMessage, Request, Reply)
D = TypeVar("D", bound=WireStruct)


def reply_data(reply: Reply, kind: type[D]) -> D:
    """``reply.data`` decoded strictly as ``kind`` (:class:`HelloData`, :class:`StatusData`...)."""
    try:
        return msgspec.convert(reply.data, kind, strict=True)
    except msgspec.ValidationError as exc:
        raise _malformed("reply", f"{reply.op} data: {_readable(exc)}") from None


# ---------------------------------------------------------------------------- encoding
class _Header(Struct):
    """The two fields checked before the rest: version, then type (other fields skipped)."""

    v: Any = None
    type: Any = None


_HEADER = msgspec.msgpack.Decoder(_Header)
_DECODERS = {
    m.TYPE: msgspec.msgpack.Decoder(m.WIRE, strict=True)
    for m in (StateMessage, CommandMessage, Request, Reply)
}
_ENCODER = msgspec.msgpack.Encoder()
_FINITE_TEXT = re.compile(r"`float` [<>]= -?1\.7976931348623157e\+308")


def _malformed(kind: str, message: str) -> ProtocolError:
    return ProtocolError("malformed", f"{kind} message: {message}")


def _readable(exc: msgspec.ValidationError) -> str:
    """msgspec's message, with the finite-range bound said as such."""
    return _FINITE_TEXT.sub("a finite `float` (not NaN or inf)", str(exc))


def mac(key: bytes, payload: bytes) -> bytes:
    """The tag of ``payload``: HMAC-SHA256 with the shared ``key`` (32 bytes)."""
    return hmac.new(key, payload, hashlib.sha256).digest()


class Codec:
    """Encodes messages to frames and decodes and validates frames, with an optional shared key.

    With a ``key`` (bytes, or str taken as UTF-8), every frame carries an HMAC-SHA256 tag over
    its payload and frames without a valid tag are rejected (``bad_key``): integrity and
    authentication, not secrecy.
    """

    def __init__(self, key: bytes | str | None = None) -> None:
        if isinstance(key, str):
            key = key.encode()
        if key is not None and len(key) == 0:
            raise ValueError("the shared key must not be empty (pass None for no key)")
        self.key = key
        """The shared key as bytes (a str key is UTF-8 encoded), or None."""

    def encode(self, message: Message, check: bool = False) -> bytes:
        """One frame: the msgpack map (with ``v`` and ``type``), then the tag if keyed.

        ``check`` decodes the payload again as the receiver will (:class:`ProtocolError` if it
        would be rejected): for content that comes from a driver.
        """
        payload = _ENCODER.encode(message.to_wire())
        if check:
            try:
                _DECODERS[message.TYPE].decode(payload)
            except msgspec.ValidationError as exc:
                raise _malformed(message.TYPE, _readable(exc)) from None
        return self.seal(payload)

    def seal(self, payload: bytes) -> bytes:
        """``payload`` with its tag appended when keyed (as is otherwise)."""
        return payload if self.key is None else payload + mac(self.key, payload)

    def decode(self, frame: bytes, expected: type[M]) -> M:
        """The message of type ``expected`` in ``frame``, or :class:`ProtocolError`.

        Checks, in order: size, tag, msgpack, map, version, type, then every field (types,
        lengths, ranges, finite numbers, no unknown or missing fields).
        """
        if len(frame) > MAX_MESSAGE_BYTES:
            raise ProtocolError("oversized", f"frame of {len(frame)} B > {MAX_MESSAGE_BYTES} B")
        payload = frame
        if self.key is not None:
            payload, tag = frame[:-MAC_BYTES], frame[-MAC_BYTES:]
            if len(frame) <= MAC_BYTES or not hmac.compare_digest(tag, mac(self.key, payload)):
                raise ProtocolError("bad_key", "frame failed HMAC authentication (shared key?)")
        try:
            header = _HEADER.decode(payload)
        except msgspec.ValidationError:
            raise ProtocolError("malformed", "a message must be a msgpack map") from None
        except msgspec.DecodeError as exc:
            hint = "" if self.key is not None else " (does the peer use a shared key?)"
            raise ProtocolError("malformed", f"not a msgpack message{hint}: {exc}") from None
        if type(header.v) is not int or header.v != PROTOCOL_VERSION:
            raise ProtocolError(
                "wrong_version",
                f"protocol version {header.v!r}; this side speaks {PROTOCOL_VERSION}",
            )
        if header.type != expected.TYPE:
            raise _malformed(expected.TYPE, f"expected type {expected.TYPE!r}, got {header.type!r}")
        try:
            wire = _DECODERS[expected.TYPE].decode(payload)
        except (msgspec.ValidationError, msgspec.DecodeError) as exc:
            raise _malformed(expected.TYPE, _readable(exc)) from None
        return expected.from_wire(wire)
