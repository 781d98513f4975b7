"""Frame-level conformance checks: ill-typed commands, a command flood, oversized and malformed
frames on both channels, bad HMAC tags (each a function of a running
:class:`~reflex_envs.hardware.conformance_checks.Conformance`)."""

from __future__ import annotations

import time
from typing import TYPE_CHECKING, Any

import msgspec
import numpy as np

from reflex_envs.hardware.probe import Probe
from reflex_envs.hardware.transport import HARD_MAX_BYTES
from reflex_envs.hardware.wire import MAX_MESSAGE_BYTES, PROTOCOL_VERSION
from reflex_envs.sim.robot import JOINTS

if TYPE_CHECKING:
    from reflex_envs.hardware.conformance_checks import Conformance


def bad_commands(c: Conformance) -> None:
    state = c.a.next_state()
    zero, n = [0.0] * len(JOINTS), len(JOINTS)
    variants: list[dict[str, Any]] = [
        {"qdot": [float("nan")] * n}, {"qdot": zero[:-1] + [float("inf")]},
        {"qdot": zero[:-1]}, {"qdot": zero + [0.0]}, {"qdot": [True] * n},
        {"qdot": ["0.1"] * n}, {"qdot": [None] * n}, {"lift": 1}, {"hold": "no"},
        {"seq": 1.5}, {"state_seq": True}, {"session": 7}, {"client": ""},
    ]  # fmt: skip
    before = c.a.counters()
    for changes in variants:
        c.a.push(c.a.command_frame(zero, state.seq, changes=changes))
    delta = c.settle(before, rejected_malformed=len(variants))
    held = c.a.next_state().holding
    ok = delta.get("rejected_malformed") == len(variants) and held
    ok = ok and "commands_accepted" not in delta
    detail = (
        f"{delta.get('rejected_malformed', 0)}/{len(variants)} rejected_malformed (NaN, inf,"
        " 14 and 16 joints, bool / str / nil floats, int / str bools, float seq, bool "
        f"state_seq, int session, empty client); robot still holding: {held}"
    )
    c.check("NaN, inf and ill-typed commands", ok, detail)


def flood(c: Conformance) -> None:
    quiet, _, _ = stamps_during(c, 0.0, c.flood_s)
    before = c.a.counters()
    flooded, sent, refused = stamps_during(c, c.flood_hz, c.flood_s)
    delta = c.settle(before)
    period_ms = 1e3 * c.period_s
    q99, qmax, f99, fmax = (
        float(np.percentile(np.diff(x) / 1e6 - period_ms, p))
        for x in (quiet, flooded) for p in (99, 100)
    )  # fmt: skip
    coalesced = delta.get("commands_coalesced", 0)
    ok = coalesced > 0 and f99 <= q99 + period_ms + c.slack_ms
    detail = (
        f"{(sent + refused) / c.flood_s:.0f} commands/s for {c.flood_s:g} s ({refused} "
        f"not queued: socket full): accepted +{delta.get('commands_accepted', 0)}, coalesced "
        f"+{coalesced}, overrun_cycles +{delta.get('overrun_cycles', 0)}; state delay "
        f"p99 {f99:.2f} / max {fmax:.2f} ms (no flood, just before: p99 {q99:.2f} / max "
        f"{qmax:.2f} ms; limit: p99 + one period)"
    )
    c.check("10 kHz command flood", ok, detail)


def stamps_during(c: Conformance, rate_hz: float, seconds: float) -> tuple[np.ndarray, int, int]:
    """Sample stamps [ns] of the states during ``seconds`` [s] of hold commands at
    ``rate_hz`` (0: none), sent in bursts each ms; and how many were queued / refused."""
    state = c.a.next_state()
    zero, stamps = np.zeros(len(JOINTS)), [state.robot.stamp_ns]
    sent = refused = 0
    start = next_ns = time.monotonic_ns()
    end, interval_ns = start + round(1e9 * seconds), round(1e9 / max(rate_hz, 1e-9))
    while (now := time.monotonic_ns()) < end:
        for state in c.a.waiting_states():
            stamps.append(state.robot.stamp_ns)
        while rate_hz > 0 and next_ns <= now:
            taken = c.a.push(c.a.command_frame(zero, state.seq, hold=True), wait=False)
            sent, refused = sent + taken, refused + (not taken)
            next_ns += interval_ns
        time.sleep(0.001)
    return np.array(stamps, dtype=np.float64), sent, refused


def bad_frames(c: Conformance) -> None:
    state = c.a.next_state()
    zero = np.zeros(len(JOINTS))
    big = c.a.codec.seal(b"\x00" * (MAX_MESSAGE_BYTES + 1000))
    good = c.a.as_map(c.a.command_frame(zero, state.seq))
    seal, pack = c.a.codec.seal, msgspec.msgpack.encode
    commands = {
        "oversized": [big],
        "malformed": [
            [seal(pack(good)), seal(pack(good))], seal(b"\xc1garbage"), seal(pack([1, 2])),
            seal(pack({**good, "extra": 1})), seal(pack({k: v for k, v in good.items()
                                                           if k != "hold"})),
        ],
        "wrong_version": [seal(pack({**good, "v": PROTOCOL_VERSION + 1}))],
    }  # fmt: skip
    before = c.a.counters()
    for frames in commands.values():
        for frame in frames:
            c.a.push(frame)
    expected = {f"rejected_{k}": len(v) for k, v in commands.items()}
    delta = c.settle(before, **expected)
    got = {k: delta.get(k, 0) for k in expected}
    c.check("oversized and malformed commands", got == expected, f"{got}")
    request = c.a.as_map(c.a.request_frame("status"))
    requests = [
        ("oversized", big), ("malformed", [seal(pack(request)), seal(pack(request))]),
        ("malformed", seal(b"\x92garbage")),
        ("malformed", seal(pack({**request, "op": "fly"}))),
        ("malformed", seal(pack({**request, "op": "reset", "args": {"seed": True}}))),
        ("wrong_version", seal(pack({**request, "v": PROTOCOL_VERSION - 1}))),
    ]  # fmt: skip
    replies = [(want, c.a.send(frame)) for want, frame in requests]
    ok = all(r.reason == want and not r.ok and r.id == 0 for want, r in replies[:3])
    ok = ok and all(r.reason == want and not r.ok for want, r in replies)
    c.check(
        "oversized and malformed requests",
        ok,
        "error replies: " + ", ".join(str(r.reason) for _, r in replies),
    )
    huge = c.a.codec.seal(b"\x00" * (HARD_MAX_BYTES + 1))
    with Probe(c.endpoint, c.key, c.timeout_s) as other:
        other.push(huge)
        time.sleep(0.1)
    alive = c.a.status().seq > state.seq
    c.check(
        "frame over ZeroMQ's 1 MiB limit",
        alive,
        "the connection is dropped by ZeroMQ (not counted); the server still serves",
    )


def bad_key(c: Conformance) -> None:
    if c.key is None:
        c.check("bad HMAC tag", None, "n/a: the server has no key")
        return
    state = c.a.next_state()
    frame = bytearray(c.a.command_frame(np.zeros(len(JOINTS)), state.seq))
    frame[-1] ^= 1
    before = c.a.counters()
    c.a.push(bytes(frame))
    c.a.push(bytes(frame[:-32]))
    request = bytearray(c.a.request_frame("status"))
    request[5] ^= 1
    reason = c.a.send(bytes(request)).reason
    delta = c.settle(before, rejected_bad_key=3)
    ok = delta.get("rejected_bad_key") == 3 and reason == "bad_key"
    detail = (
        "tampered and untagged commands, tampered request: rejected_bad_key "
        f"+{delta.get('rejected_bad_key', 0)}, reply reason {reason!r}"
    )
    c.check("bad HMAC tag", ok, detail)
