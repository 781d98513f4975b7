"""The conformance checks of a live robot server: the runner, and the session-level checks.

Frame-level checks (ill-typed commands, the flood, oversized and malformed frames, bad tags) are
in :mod:`~reflex_envs.hardware.conformance_frames`; the command line in
:mod:`~reflex_envs.hardware.conformance`.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from reflex_envs.hardware import conformance_frames as frames
from reflex_envs.hardware.errors import ProtocolError, RobotConnectionError
from reflex_envs.hardware.probe import Probe
from reflex_envs.hardware.protocol import StateMessage, reply_data
from reflex_envs.hardware.transport import is_loopback
from reflex_envs.hardware.wire import PROTOCOL_VERSION, HelloData, OperationData
from reflex_envs.sim.robot import JOINTS

_SETTLE_S = 1.0
"""Longest wait for the server's counters to show what was sent [s]."""


@dataclass(frozen=True)
class Check:
    """One line of the table: ``passed`` None means not applicable (e.g. keyed-only checks)."""

    name: str
    passed: bool | None
    detail: str


class Conformance:
    """The checks, in order, against the server at ``endpoint`` (see the module docstring)."""

    def __init__(
        self,
        endpoint: str,
        key: bytes | str | None = None,
        flood_hz: float = 10_000.0,
        flood_s: float = 1.0,
        timeout_s: float = 1.0,
        slack_ms: float = 0.0,
    ) -> None:
        self.endpoint, self.key = endpoint, key
        self.flood_hz, self.flood_s, self.timeout_s = flood_hz, flood_s, timeout_s
        self.slack_ms = slack_ms
        """Added to every timing limit [ms] (a shared or loaded host; 0: the spec's limits)."""
        self.a = Probe(endpoint, key, timeout_s)
        self.same_clock = is_loopback(self.a.endpoints.host)
        """Loopback: the server's stamps and this process share the host's monotonic clock."""
        self.checks: list[Check] = []
        self.frames: dict[str, bytes] = {}

    # ------------------------------------------------------------------ running
    def run(self) -> list[Check]:
        """Every check (a step that raises fails and the run goes on, unless it is the first)."""
        steps: list[Callable[[Conformance], None]] = [
            Conformance.handshake, Conformance.state_stream, Conformance.reset_and_enable,
            Conformance.motion, Conformance.watchdog, frames.bad_commands, Conformance.clamping,
            Conformance.stale_and_replayed_commands, Conformance.foreign_commands,
            Conformance.estop_latch, Conformance.request_binding, Conformance.displaced,
            frames.flood, frames.bad_frames, frames.bad_key,
        ]  # fmt: skip
        try:
            for i, step in enumerate(steps):
                try:
                    step(self)
                except (TimeoutError, ProtocolError, RobotConnectionError, AssertionError) as exc:
                    self.check(step.__name__.replace("_", " "), False, f"error: {exc}")
                    if i == 0:
                        break
        finally:
            try:
                self.a.call("disable")
            except (TimeoutError, ProtocolError):
                pass
            self.a.close()
        return self.checks

    def check(self, name: str, passed: bool | None, detail: str) -> None:
        self.checks.append(Check(name, None if passed is None else bool(passed), detail))

    def settle(self, before: dict[str, int], **expected: int) -> dict[str, int]:
        """Counter increments since ``before`` once each named one reached its expected
        increment (or after _SETTLE_S); all increments."""
        end = time.monotonic() + _SETTLE_S
        while True:
            now = self.a.counters()
            delta = {k: v - before.get(k, 0) for k, v in now.items() if v != before.get(k, 0)}
            if all(delta.get(k, 0) >= v for k, v in expected.items()) or time.monotonic() > end:
                return delta
            time.sleep(0.02)

    def stream(self, qdot: np.ndarray, seconds: float) -> tuple[StateMessage, int]:
        """Answer every state with ``qdot`` for ``seconds``; the last state, the last send [ns]."""
        state = self.a.next_state()
        end, sent = time.monotonic() + seconds, 0
        while time.monotonic() < end:
            self.a.push(self.a.command_frame(qdot, state.seq))
            sent = time.monotonic_ns()
            state = self.a.next_state(state.seq)
        return state, sent

    def toward_middle(self, scale: float) -> np.ndarray:
        """``scale`` x the last joint's velocity limit toward the middle of its range [rad/s]."""
        state = self.a.next_state()
        j = len(JOINTS) - 1
        middle = 0.5 * (self.info.q_min[j] + self.info.q_max[j])
        qdot = np.zeros(len(JOINTS))
        qdot[j] = scale * self.info.v_max[j] * (1.0 if state.robot.qpos[j] <= middle else -1.0)
        return qdot

    # ------------------------------------------------------------------ checks
    def handshake(self) -> None:
        probe = self.a.send(self.a.request_frame("hello", session=""))
        learnt = not probe.ok and probe.reason == "wrong_session" and bool(probe.session)
        self.check("hello without session refused", learnt, f"reason {probe.reason!r}")
        self.a.session = probe.session
        reply, self.frames["hello"] = self.a.call("hello")
        info = self.info = reply_data(reply, HelloData)
        state = self.a.next_state(info.seq)
        ok = (
            reply.ok and info.protocol == PROTOCOL_VERSION and tuple(info.joints) == JOINTS
            and info.client == self.a.client and state.controller == self.a.client
            and info.keyed == (self.key is not None)
        )  # fmt: skip
        self.period_s = 1.0 / info.rate_hz
        self.check(
            "handshake",
            ok,
            f"protocol {info.protocol}, driver {info.driver!r}, {info.rate_hz:g} Hz, watchdog "
            f"{1e3 * info.watchdog_s:g} ms, max state age {info.max_state_age}, keyed "
            f"{info.keyed}; the state names this client as controller",
        )

    def state_stream(self) -> None:
        got = self.a.states(1.0)
        seqs = np.array([s.seq for _, s in got])
        stamps = np.array([s.robot.stamp_ns for _, s in got], dtype=np.float64)
        intervals = np.diff(stamps) / 1e6
        rate = 1e3 * len(intervals) / intervals.sum()
        p50, p99, worst = np.percentile(intervals, [50, 99, 100])
        gaps = int((np.diff(seqs) != 1).sum())
        period_ms = 1e3 * self.period_s
        mean_off = abs(float(intervals.mean()) - period_ms)
        ok = mean_off <= 0.05 * period_ms + self.slack_ms / 10 and gaps == 0
        ok = ok and p99 <= 2 * period_ms + self.slack_ms
        detail = (
            f"{rate:.1f} Hz over {len(got)} states; sample interval p50 {p50:.2f} / p99 "
            f"{p99:.2f} / max {worst:.2f} ms (period {period_ms:g} ms); {gaps} seq gaps"
        )
        self.check("state rate and jitter", ok, detail)

    def reset_and_enable(self) -> None:
        reply, self.frames["reset"] = self.a.call("reset", {"seed": 0})
        op_id = reply_data(reply, OperationData).op_id
        end = time.monotonic() + 60.0
        while (status := self.a.status()).op_done < op_id and time.monotonic() < end:
            time.sleep(0.02)
        reply, self.frames["enable"] = self.a.call("enable")
        state = self.a.state_where(lambda s: s.mode == "enabled", 0.1)
        ok = status.op_error is None and reply.ok and state.mode == "enabled" and state.holding
        self.check("reset, enable", ok, f"reset op {op_id} done; mode {state.mode!r}, holding")

    def motion(self) -> None:
        before = self.a.counters()
        state, _ = self.stream(self.toward_middle(0.1), 0.25)
        delta = self.settle(before)
        ok = not state.holding and delta.get("commands_accepted", 0) > 20
        detail = f"{delta.get('commands_accepted', 0)} accepted in 0.25 s; holding {state.holding}"
        self.check("commands applied", ok, detail)

    def watchdog(self) -> None:
        before = self.a.counters()
        state, sent = self.stream(self.toward_middle(0.1), 0.1)
        last_moving = state
        end = time.monotonic() + self.info.watchdog_s + 0.5
        while not state.holding and time.monotonic() < end:
            last_moving, state = state, self.a.next_state(state.seq)
        seen_ms = (time.monotonic_ns() - sent) / 1e6
        holds = self.settle(before, watchdog_holds=1).get("watchdog_holds", 0)
        limit_ms = 1e3 * self.info.watchdog_s
        if self.same_clock:  # loopback: the server's stamps are on this host's monotonic clock
            early, late = ((s.robot.stamp_ns - sent) / 1e6 for s in (last_moving, state))
            # The watchdog runs from the command's arrival, a little after it was sent.
            ok = limit_ms <= late <= limit_ms + 1e3 * self.period_s + 1.0 + self.slack_ms
            when = f"the hold fell between samples {early:.1f} and {late:.1f} ms after"
        else:
            ok = seen_ms <= limit_ms + 1e3 * self.period_s + 3.0 + self.slack_ms
            when = f"the first holding state arrived {seen_ms:.1f} ms after"
        detail = (
            f"{when} the last command (watchdog {limit_ms:g} ms, states every "
            f"{1e3 * self.period_s:g} ms); watchdog_holds +{holds}"
        )
        self.check("watchdog hold", ok and state.holding and holds >= 1, detail)

    def clamping(self) -> None:
        before = self.a.counters()
        qdot = self.toward_middle(10.0)
        state, _ = self.stream(qdot, 3 * self.period_s)
        j = len(JOINTS) - 1
        delta = self.settle(before, commands_clamped=1)
        speed = abs(self.a.next_state(state.seq).robot.qvel[j])
        ok = delta.get("commands_clamped", 0) >= 1 and speed <= 1.1 * self.info.v_max[j]
        detail = (
            f"{abs(qdot[j]):.2f} rad/s asked, limit {self.info.v_max[j]:.2f}: commands_clamped "
            f"+{delta.get('commands_clamped', 0)}, measured {speed:.2f} rad/s"
        )
        self.check("clamping to velocity limits", ok, detail)

    def stale_and_replayed_commands(self) -> None:
        zero = np.zeros(len(JOINTS))
        old = self.a.next_state()
        fresh = self.a.next_state(old.seq + self.info.max_state_age + 1)
        before = self.a.counters()
        self.a.push(self.a.command_frame(zero, old.seq))
        self.settle(before, rejected_stale=1)
        self.a.push(self.a.command_frame(zero, fresh.seq + 1000))
        stale = self.settle(before, rejected_stale=2).get("rejected_stale", 0)
        self.check(
            "stale commands",
            stale == 2,
            f"answering a state {fresh.seq - old.seq} states old and one from the future: "
            f"rejected_stale +{stale}",
        )
        state = self.a.next_state()
        good = self.a.command_frame(zero, state.seq, hold=True)
        lower_seq = {"seq": self.a.cmd_seq - 3}
        lower = self.a.command_frame(zero, state.seq, hold=True, changes=lower_seq)
        before = self.a.counters()
        for frame, expected in ((good, {"commands_accepted": 1}), (good, {"rejected_replayed": 1}),
                                (lower, {"rejected_replayed": 2})):  # one at a time
            self.a.push(frame)
            delta = self.settle(before, **expected)
        ok = delta.get("rejected_replayed") == 2 and delta.get("commands_accepted") == 1
        detail = (
            f"one command sent twice, one with a lower seq: commands_accepted "
            f"+{delta.get('commands_accepted', 0)}, rejected_replayed "
            f"+{delta.get('rejected_replayed', 0)}"
        )
        self.check("replayed commands", ok, detail)

    def foreign_commands(self) -> None:
        state = self.a.next_state()
        zero = np.zeros(len(JOINTS))
        before = self.a.counters()
        self.a.push(self.a.command_frame(zero, state.seq, changes={"session": "0" * 32}))
        self.a.push(self.a.command_frame(zero, state.seq, changes={"client": "not-the-controller"}))
        delta = self.settle(before, rejected_wrong_session=1, rejected_not_controller=1)
        ok = delta.get("rejected_wrong_session") == 1 and delta.get("rejected_not_controller") == 1
        detail = (
            f"rejected_wrong_session +{delta.get('rejected_wrong_session', 0)}, "
            f"rejected_not_controller +{delta.get('rejected_not_controller', 0)}"
        )
        self.check("foreign-session and non-controller commands", ok, detail)

    def estop_latch(self) -> None:
        reply, _ = self.a.call("estop")
        state = self.a.state_where(lambda s: s.mode == "estop", 0.1)
        latched = reply.ok and state.mode == "estop" and state.holding
        before = self.a.counters()
        for _ in range(5):
            state = self.a.next_state(state.seq)
            self.a.push(self.a.command_frame(np.zeros(len(JOINTS)), state.seq))
        ignored = self.settle(before, ignored_not_enabled=5).get("ignored_not_enabled", 0)
        refused = [self.a.call(op)[0].reason for op in ("home", "reset")]
        still = self.a.next_state().mode
        ok = latched and ignored == 5 and refused == ["estopped", "estopped"]
        detail = (
            f"mode {state.mode!r}; 5 commands: ignored_not_enabled +{ignored}; home, reset "
            f"refused: {refused}; mode after {still!r}"
        )
        self.check("e-stop latch", ok and still == "estop", detail)
        before = self.a.counters()
        reasons = {op: self.a.send(self.frames[op]).reason for op in ("enable", "reset", "hello")}
        state = self.a.next_state()
        replays = self.settle(before, rejected_replayed=3).get("rejected_replayed", 0)
        ok = set(reasons.values()) == {"replayed"} and state.mode == "estop" and replays == 3
        detail = (
            f"recorded enable, reset, hello sent again: {reasons}; mode {state.mode!r}; "
            f"rejected_replayed +{replays}"
        )
        self.check("replayed requests after e-stop", ok, detail)
        reply, _ = self.a.call("enable")
        state = self.a.state_where(lambda s: s.mode == "enabled", 0.1)
        ok = reply.ok and state.mode == "enabled"
        self.check("enable clears the e-stop", ok, f"mode {state.mode!r}")

    def request_binding(self) -> None:
        before = self.a.counters()
        wrong = self.a.send(self.a.request_frame("status", session="f" * 32)).reason
        self.a.seq -= 10
        lower = self.a.send(self.a.request_frame("status")).reason
        self.a.seq += 10
        delta = self.settle(before, rejected_wrong_session=1, rejected_replayed=1)
        ok = (wrong, lower) == ("wrong_session", "replayed")
        ok = ok and delta.get("rejected_wrong_session") == 1 and delta.get("rejected_replayed") == 1
        detail = f"foreign session: {wrong!r}; lower seq: {lower!r}"
        self.check("foreign-session and out-of-order requests", ok, detail)

    def displaced(self) -> None:
        with Probe(self.endpoint, self.key, self.timeout_s) as b:
            reply, _ = b.call("hello")
            taken = time.monotonic_ns()
            state = self.a.next_state(reply_data(reply, HelloData).seq)
            seen_ms = (time.monotonic_ns() - taken) / 1e6
            before = self.a.counters()
            self.a.push(self.a.command_frame(np.zeros(len(JOINTS)), state.seq))
            enable = self.a.call("enable")[0].reason
            delta = self.settle(before, rejected_not_controller=2)
            ok = state.controller == b.client and enable == "not_controller"
            ok = ok and seen_ms <= 1e3 * self.info.watchdog_s
            ok = ok and delta.get("rejected_not_controller") == 2
            detail = (
                f"another client's hello: the next state names it ({seen_ms:.1f} ms); the old "
                f"controller's command and enable refused (not_controller +"
                f"{delta.get('rejected_not_controller', 0)})"
            )
            self.check("displaced controller", ok, detail)
        self.a.call("hello")
