"""The wire protocol: the four message types, their msgpack encoding, validation and version.

Every message is one ZeroMQ frame: a msgpack map with ``"v"`` (:data:`PROTOCOL_VERSION`) and
``"type"``, followed, when a shared key is set, by a 32-byte HMAC-SHA256 tag of the map's bytes.
Arrays travel as (nested) msgpack arrays of float64 in :data:`~reflex_envs.sim.robot.JOINTS`
order; units rad, rad/s, m, N; tactile rows in each fingertip's own frame. docs/hardware.md is
the specification; :class:`Codec` enforces it and raises :class:`ProtocolError` on anything else.
"""

from __future__ import annotations

import hashlib
import hmac
from dataclasses import dataclass, field
from typing import Any, ClassVar, TypeVar

import msgpack
import numpy as np

from reflex_envs.hardware.driver import EpisodeOutcome, RobotState
from reflex_envs.hardware.errors import ProtocolError
from reflex_envs.sensors import TactileReading
from reflex_envs.sensors.reading import N_FINGERTIPS
from reflex_envs.sim.robot import JOINTS

PROTOCOL_VERSION = 1
"""Carried by every message as ``"v"``; a message with another version is rejected."""
MAX_MESSAGE_BYTES = 16_384
"""Largest accepted frame [bytes], tag included (a state is ~0.6 kB, a command ~0.3 kB)."""
MAC_BYTES = 32
"""Length of the HMAC-SHA256 tag appended to each frame when a shared key is set [bytes]."""
OPS = ("hello", "enable", "disable", "home", "reset", "estop", "status")
"""Control operations (requests on the control channel)."""
MODES = ("disabled", "enabled", "busy", "estop")
"""Server modes: commands are applied only when ``"enabled"``; ``"busy"`` during home/reset."""
_MAX_STR = 64
_MAX_METRICS = 32
_N = len(JOINTS)


# ---------------------------------------------------------------------------- field checks
def _fail(kind: str, message: str) -> ProtocolError:
    return ProtocolError("malformed", f"{kind} message: {message}")


def _int(d: dict[str, Any], key: str, kind: str, minimum: int = 0) -> int:
    value = d.get(key)
    if type(value) is not int or not minimum <= value < 2**63:
        raise _fail(kind, f"{key!r} must be an integer >= {minimum}, got {value!r}")
    return value


def _bool(d: dict[str, Any], key: str, kind: str) -> bool:
    value = d.get(key)
    if type(value) is not bool:
        raise _fail(kind, f"{key!r} must be a boolean, got {value!r}")
    return value


def _str(d: dict[str, Any], key: str, kind: str, choices: tuple[str, ...] | None = None) -> str:
    value = d.get(key)
    if not isinstance(value, str) or len(value) > _MAX_STR:
        raise _fail(kind, f"{key!r} must be a string of at most {_MAX_STR} characters")
    if choices is not None and value not in choices:
        raise _fail(kind, f"{key!r} must be one of {', '.join(choices)}, got {value!r}")
    return value


def _array(d: dict[str, Any], key: str, kind: str, shape: tuple[int, ...]) -> np.ndarray:
    value = d.get(key)
    try:
        if not isinstance(value, list):
            raise TypeError
        a = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise _fail(kind, f"{key!r} must be an array of numbers of shape {shape}") from None
    if a.shape != shape:
        raise _fail(kind, f"{key!r} must have shape {shape}, got {a.shape}")
    if not np.isfinite(a).all():
        raise _fail(kind, f"{key!r} contains NaN or inf")
    return a


def _map(d: dict[str, Any], key: str, kind: str) -> dict[str, Any]:
    value = d.get(key)
    if not isinstance(value, dict):
        raise _fail(kind, f"{key!r} must be a map")
    return value


def _scalars(value: dict[str, Any], kind: str) -> dict[str, Any]:
    """A map of at most 32 short-named scalars (None, bool, int, float, short str)."""
    if len(value) > _MAX_METRICS:
        raise _fail(kind, f"at most {_MAX_METRICS} metrics")
    for name, item in value.items():
        scalar = item is None or isinstance(item, bool | int | float)
        if not (isinstance(name, str) and len(name) <= _MAX_STR) or not (
            scalar or (isinstance(item, str) and len(item) <= _MAX_STR)
        ):
            raise _fail(kind, f"metric {name!r} must be a scalar or a short string")
    return value


# ---------------------------------------------------------------------------- messages
@dataclass(frozen=True)
class StateMessage:
    """Server -> clients at the state rate: one robot sample plus the server's view.

    ``seq`` increases by one per state (1 is the first); ``cmd_state_seq`` is the ``state_seq``
    of the last command applied before the sample (0: none), so a client can tell whether its
    command made the cycle; ``episode`` counts completed resets.
    """

    TYPE: ClassVar[str] = "state"
    session: str
    seq: int
    mode: str
    holding: bool
    episode: int
    cmd_state_seq: int
    robot: RobotState

    def to_wire(self) -> dict[str, Any]:
        r = self.robot
        outcome = None
        if r.outcome is not None:
            outcome = {
                "terminated": r.outcome.terminated,
                "truncated": r.outcome.truncated,
                "metrics": r.outcome.metrics,
            }
        return {
            "session": self.session,
            "seq": self.seq,
            "stamp_ns": r.stamp_ns,
            "qpos": r.qpos.tolist(),
            "qvel": r.qvel.tolist(),
            "tactile": {
                "prob": r.tactile.prob.tolist(),
                "point": r.tactile.point.tolist(),
                "force": r.tactile.force.tolist(),
            },
            "mode": self.mode,
            "holding": self.holding,
            "lifting": r.lifting,
            "episode": self.episode,
            "cmd_state_seq": self.cmd_state_seq,
            "outcome": outcome,
        }

    @classmethod
    def from_wire(cls, d: dict[str, Any]) -> StateMessage:
        k = cls.TYPE
        tactile = _map(d, "tactile", k)
        reading = TactileReading(
            prob=_array(tactile, "prob", k, (N_FINGERTIPS,)),
            point=_array(tactile, "point", k, (N_FINGERTIPS, 3)),
            force=_array(tactile, "force", k, (N_FINGERTIPS, 3)),
        )
        outcome = None
        if d.get("outcome") is not None:
            o = _map(d, "outcome", k)
            outcome = EpisodeOutcome(
                terminated=_bool(o, "terminated", k),
                truncated=_bool(o, "truncated", k),
                metrics=_scalars(_map(o, "metrics", k), k),
            )
        robot = RobotState(
            qpos=_array(d, "qpos", k, (_N,)),
            qvel=_array(d, "qvel", k, (_N,)),
            tactile=reading,
            stamp_ns=_int(d, "stamp_ns", k),
            lifting=_bool(d, "lifting", k),
            outcome=outcome,
        )
        return cls(
            session=_str(d, "session", k),
            seq=_int(d, "seq", k, 1),
            mode=_str(d, "mode", k, MODES),
            holding=_bool(d, "holding", k),
            episode=_int(d, "episode", k),
            cmd_state_seq=_int(d, "cmd_state_seq", k),
            robot=robot,
        )


@dataclass(frozen=True)
class CommandMessage:
    """Client -> server, once per state: joint velocities ``qdot`` [rad/s] (15,) and flags.

    ``session`` and ``client`` come from the hello reply; ``seq`` increases per command;
    ``state_seq`` is the newest state the client had seen (the server rejects it as stale when
    that state is older than the watchdog). ``hold`` asks the server to hold instead of moving;
    ``lift`` asks the driver for the lift test.
    """

    TYPE: ClassVar[str] = "command"
    session: str
    client: int
    seq: int
    state_seq: int
    qdot: np.ndarray
    lift: bool = False
    hold: bool = False

    def to_wire(self) -> dict[str, Any]:
        return {
            "session": self.session,
            "client": self.client,
            "seq": self.seq,
            "state_seq": self.state_seq,
            "qdot": self.qdot.tolist(),
            "lift": self.lift,
            "hold": self.hold,
        }

    @classmethod
    def from_wire(cls, d: dict[str, Any]) -> CommandMessage:
        k = cls.TYPE
        return cls(
            session=_str(d, "session", k),
            client=_int(d, "client", k, 1),
            seq=_int(d, "seq", k, 1),
            state_seq=_int(d, "state_seq", k, 1),
            qdot=_array(d, "qdot", k, (_N,)),
            lift=_bool(d, "lift", k),
            hold=_bool(d, "hold", k),
        )


_REQUEST_ARGS: dict[str, dict[str, type]] = {
    "reset": {"seed": int},
    "status": {"clear_stats": bool},
}
"""Optional arguments per operation, with their types (``seed`` may also be None)."""


@dataclass(frozen=True)
class Request:
    """Client -> server on the control channel: ``op`` (:data:`OPS`) with optional ``args``
    (``reset``: ``seed`` int >= 0 or None; ``status``: ``clear_stats`` bool). ``id`` is echoed."""

    TYPE: ClassVar[str] = "request"
    id: int
    op: str
    args: dict[str, Any] = field(default_factory=dict)

    def to_wire(self) -> dict[str, Any]:
        return {"id": self.id, "op": self.op, "args": self.args}

    @classmethod
    def from_wire(cls, d: dict[str, Any]) -> Request:
        k = cls.TYPE
        op = _str(d, "op", k, OPS)
        args = _map(d, "args", k)
        allowed = _REQUEST_ARGS.get(op, {})
        for name, value in args.items():
            if name not in allowed:
                raise _fail(k, f"{op!r} takes no argument {name!r}; valid: {sorted(allowed)}")
            if name == "seed" and value is None:
                continue
            if type(value) is not allowed[name] or (name == "seed" and not 0 <= value < 2**63):
                raise _fail(k, f"argument {name!r} of {op!r} has a bad value {value!r}")
        return cls(id=_int(d, "id", k), op=op, args=args)


@dataclass(frozen=True)
class Reply:
    """Server -> client, one per request: ``ok`` or an ``error``, the server's ``session``,
    ``mode`` and ``episode``, and op-specific ``data`` (see docs/hardware.md). ``id`` echoes the
    request's (0 when the request could not be read)."""

    TYPE: ClassVar[str] = "reply"
    id: int
    op: str
    ok: bool
    error: str | None
    session: str
    mode: str
    episode: int
    data: dict[str, Any] = field(default_factory=dict)

    def to_wire(self) -> dict[str, Any]:
        return {
            "id": self.id,
            "op": self.op,
            "ok": self.ok,
            "error": self.error,
            "session": self.session,
            "mode": self.mode,
            "episode": self.episode,
            "data": self.data,
        }

    @classmethod
    def from_wire(cls, d: dict[str, Any]) -> Reply:
        k = cls.TYPE
        error = d.get("error")
        if error is not None and not isinstance(error, str):
            raise _fail(k, "'error' must be a string or nil")
        return cls(
            id=_int(d, "id", k),
            op=_str(d, "op", k),
            ok=_bool(d, "ok", k),
            error=error,
            session=_str(d, "session", k),
            mode=_str(d, "mode", k, MODES),
            episode=_int(d, "episode", k),
            data=_map(d, "data", k),
        )


Message = StateMessage | CommandMessage | Request | Reply
M = TypeVar("M", StateMessage, CommandMessage, Request, Reply)


# ---------------------------------------------------------------------------- encoding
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

    def encode(self, message: Message) -> bytes:
        """One frame: the msgpack map (with ``v`` and ``type``), then the tag if keyed."""
        wire = {"v": PROTOCOL_VERSION, "type": message.TYPE, **message.to_wire()}
        payload = msgpack.packb(wire, use_bin_type=True)
        if self.key is None:
            return payload
        return payload + hmac.new(self.key, payload, hashlib.sha256).digest()

    def decode(self, frame: bytes, expected: type[M]) -> M:
        """The message of type ``expected`` in ``frame``, or :class:`ProtocolError`.

        Checks, in order: size, tag, msgpack, version, type, then every field (types, shapes,
        finite numbers, known names).
        """
        if len(frame) > MAX_MESSAGE_BYTES:
            raise ProtocolError("oversized", f"frame of {len(frame)} B > {MAX_MESSAGE_BYTES} B")
        payload = frame
        if self.key is not None:
            payload, tag = frame[:-MAC_BYTES], frame[-MAC_BYTES:]
            good = hmac.new(self.key, payload, hashlib.sha256).digest()
            if len(frame) <= MAC_BYTES or not hmac.compare_digest(tag, good):
                raise ProtocolError("bad_key", "frame failed HMAC authentication (shared key?)")
        try:
            wire = msgpack.unpackb(payload, raw=False, strict_map_key=True)
        except (ValueError, TypeError, msgpack.UnpackException) as exc:
            hint = "" if self.key is not None else " (does the peer use a shared key?)"
            raise ProtocolError("malformed", f"not a msgpack message{hint}: {exc}") from None
        if not isinstance(wire, dict):
            raise ProtocolError("malformed", "a message must be a msgpack map")
        version = wire.get("v")
        if version != PROTOCOL_VERSION:
            raise ProtocolError(
                "wrong_version",
                f"protocol version {version!r}; this side speaks {PROTOCOL_VERSION}",
            )
        if wire.get("type") != expected.TYPE:
            raise _fail(expected.TYPE, f"expected type {expected.TYPE!r}, got {wire.get('type')!r}")
        return expected.from_wire(wire)
