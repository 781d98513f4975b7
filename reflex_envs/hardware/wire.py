"""The wire schema: every message, argument and reply-data struct, with its field types.

msgspec structs decoded strictly (``strict=True``, unknown fields refused): an int is never a
bool or a float, a float is finite and never a bool or a string (an integer is read as its
float value), strings and arrays have fixed length bounds, numbers their ranges. docs/hardware.md
tabulates the same fields; :mod:`~reflex_envs.hardware.protocol` turns them into messages.
"""

from __future__ import annotations

import sys
from typing import Annotated, Any, Literal

from msgspec import Meta, Struct

from reflex_envs.sensors.reading import N_FINGERTIPS
from reflex_envs.sim.robot import JOINTS

PROTOCOL_VERSION = 2
"""Carried by every message as ``"v"``; a message with another version is rejected."""
MAX_MESSAGE_BYTES = 16_384
"""Largest accepted frame [bytes], tag included (a state is ~0.6 kB, a command ~0.3 kB)."""
MAC_BYTES = 32
"""Length of the HMAC-SHA256 tag appended to each frame when a shared key is set [bytes]."""
MAX_TEXT = 64
"""Longest string anywhere in a message (names, sessions, client ids, metric values) [chars]."""
MAX_ERROR = 1024
"""Longest error string (a reply's ``error``, status ``last_error`` / ``op_error``) [chars]."""
MAX_METRICS = 32
"""Most entries in an outcome's ``metrics`` or a reset's metadata."""
OPS = ("hello", "enable", "disable", "home", "reset", "estop", "status")
"""Control operations (requests on the control channel)."""
MODES = ("disabled", "enabled", "busy", "estop")
"""Server modes: commands are applied only when ``"enabled"``; ``"busy"`` during home/reset."""
_N = len(JOINTS)
_INT_MAX = 2**63 - 1
_FLOAT_MAX = sys.float_info.max

# ---------------------------------------------------------------------------- field types
Finite = Annotated[float, Meta(ge=-_FLOAT_MAX, le=_FLOAT_MAX)]
"""A finite float (NaN and inf fail the range); an integer is read as its float value."""
Probability = Annotated[float, Meta(ge=0.0, le=1.0)]
Count = Annotated[int, Meta(ge=0, le=_INT_MAX)]
Positive = Annotated[int, Meta(ge=1, le=_INT_MAX)]
Text = Annotated[str, Meta(max_length=MAX_TEXT)]
Name = Annotated[str, Meta(min_length=1, max_length=MAX_TEXT)]
LongText = Annotated[str, Meta(max_length=MAX_ERROR)]
JointVector = Annotated[list[Finite], Meta(min_length=_N, max_length=_N)]
Vec3 = Annotated[list[Finite], Meta(min_length=3, max_length=3)]
Rows = Annotated[list[Vec3], Meta(min_length=N_FINGERTIPS, max_length=N_FINGERTIPS)]
PerTip = Annotated[list[Probability], Meta(min_length=N_FINGERTIPS, max_length=N_FINGERTIPS)]
Scalar = None | bool | int | float | Text
Metrics = Annotated[dict[Text, Scalar], Meta(max_length=MAX_METRICS)]
Mode = Literal["disabled", "enabled", "busy", "estop"]
Op = Literal["hello", "enable", "disable", "home", "reset", "estop", "status"]


class WireStruct(Struct, forbid_unknown_fields=True, frozen=True, kw_only=True):
    """Base of the wire structs: unknown fields are rejected."""


class TactileWire(WireStruct, kw_only=True):
    prob: PerTip
    point: Rows
    force: Rows


class OutcomeWire(WireStruct, kw_only=True):
    terminated: bool
    truncated: bool
    metrics: Metrics


class StateWire(WireStruct, kw_only=True):
    v: Literal[PROTOCOL_VERSION] = PROTOCOL_VERSION
    type: Literal["state"] = "state"
    session: Name
    seq: Positive
    stamp_ns: Count
    qpos: JointVector
    qvel: JointVector
    tactile: TactileWire
    mode: Mode
    holding: bool
    lifting: bool
    episode: Count
    cmd_state_seq: Count
    controller: Text
    outcome: OutcomeWire | None


class CommandWire(WireStruct, kw_only=True):
    v: Literal[PROTOCOL_VERSION] = PROTOCOL_VERSION
    type: Literal["command"] = "command"
    session: Name
    client: Name
    seq: Positive
    state_seq: Positive
    qdot: JointVector
    lift: bool
    hold: bool


class RequestWire(WireStruct, kw_only=True):
    v: Literal[PROTOCOL_VERSION] = PROTOCOL_VERSION
    type: Literal["request"] = "request"
    id: Count
    op: Op
    args: dict[Text, Any] = {}
    session: Text
    client: Name
    seq: Positive


class ReplyWire(WireStruct, kw_only=True):
    v: Literal[PROTOCOL_VERSION] = PROTOCOL_VERSION
    type: Literal["reply"] = "reply"
    id: Count
    op: Text
    ok: bool
    error: LongText | None
    reason: Text | None
    session: Name
    mode: Mode
    episode: Count
    data: dict[Text, Any]


# Arguments of each op (absent ones take the default) and the data of the replies that carry any.
class NoArgs(WireStruct, kw_only=True):
    pass


class ResetArgs(WireStruct, kw_only=True):
    seed: Count | None = None


class StatusArgs(WireStruct, kw_only=True):
    clear_stats: bool = False


OP_ARGS: dict[str, type[WireStruct]] = {"reset": ResetArgs, "status": StatusArgs}
"""The argument struct of each op (the others take none: :class:`NoArgs`)."""


class HelloData(WireStruct, kw_only=True):
    protocol: Positive
    client: Name
    seq: Count
    driver: Text
    rate_hz: Annotated[float, Meta(gt=0.0, le=_FLOAT_MAX)]
    watchdog_s: Annotated[float, Meta(gt=0.0, le=_FLOAT_MAX)]
    max_state_age: Positive
    joints: Annotated[list[Name], Meta(min_length=_N, max_length=_N)]
    q_min: JointVector
    q_max: JointVector
    v_max: JointVector
    keyed: bool


class OperationData(WireStruct, kw_only=True):
    op_id: Positive


class LatencyData(WireStruct, kw_only=True):
    count: Count
    p50: Finite | None = None
    p99: Finite | None = None
    max: Finite | None = None
    mean: Finite | None = None


class StatusData(WireStruct, kw_only=True):
    busy: bool
    op_done: Count
    op_error: LongText | None
    op_result: Metrics
    seq: Count
    holding: bool
    controller: Text
    last_error: LongText | None
    counters: dict[Text, Count]
    latency_ms: LatencyData
