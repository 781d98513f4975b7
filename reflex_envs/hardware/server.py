"""RobotServer: a RobotDriver behind the protocol, with the safety logic that protects it."""

from __future__ import annotations

import logging
import threading
import time
from collections import Counter, deque
from typing import Any

import numpy as np

from reflex_envs.hardware.binding import ERRORS as BINDING_ERRORS
from reflex_envs.hardware.binding import ClientTable, new_session
from reflex_envs.hardware.driver import RobotDriver
from reflex_envs.hardware.errors import ProtocolError
from reflex_envs.hardware.protocol import (
    MAX_ERROR,
    PROTOCOL_VERSION,
    Codec,
    CommandMessage,
    Reply,
    Request,
    StateMessage,
)
from reflex_envs.hardware.safety import clamp_command
from reflex_envs.hardware.transport import (
    DEFAULT_HOST,
    DEFAULT_PORT,
    ServerSockets,
    is_loopback,
    single_frame,
)
from reflex_envs.sim.robot import JOINTS

logger = logging.getLogger(__name__)

WATCHDOG_S = 0.05
"""Default watchdog [s]: the robot holds this long after the last fresh command."""
_LATENCY_SAMPLES = 1 << 16
"""Latency samples kept (5.5 min at 200 Hz); older ones are dropped."""
_PUBLISH_RING = 64
"""Publication times kept, by state seq (more than the oldest state a command may answer)."""
_SHORT_SLEEP_NS = 200_000
"""Longest sleep [ns] in the last millisecond before a cycle (ZeroMQ polls in whole ms)."""
_COMMAND_BATCH = 64
"""Most commands read between two looks at the clock (a flood cannot delay a cycle by more)."""
_CONTROLLER_OPS = frozenset({"enable", "disable", "home", "reset"})
"""Requests only the controlling client may make (hello, status and estop: anyone)."""
ERRORS = {
    **BINDING_ERRORS,
    "not_controller": "not_controller: another client is in control; send hello to take it",
    "busy": "busy: a home or reset is running",
    "estopped": "e-stopped: send enable first",
}
"""Every error string a reply can carry, by reason, besides ``rejected (<reason>): ...`` for a
request that could not be read and ``driver.<call> failed: ...`` (reason ``driver_error``)."""


class _Refused(Exception):
    """A valid request the server will not carry out now (busy, e-stopped, driver failure)."""

    def __init__(self, reason: str, message: str) -> None:
        super().__init__(message)
        self.reason = reason


class RobotServer:
    """Serves a :class:`RobotDriver` over the protocol of docs/hardware.md, from one thread.

    The loop runs at ``driver.rate_hz``. Each cycle it reads the driver's state and publishes
    it; between cycles it takes commands as they arrive and answers control requests. ``home``
    and ``reset`` run on a worker thread (mode ``"busy"``: no states, no commands, status and
    e-stop still answered). Safety is enforced here, not by clients:

    * every command is clamped to the driver's velocity limits and so that one period of it
      keeps each joint inside its position limits (:func:`clamp_command`);
    * a watchdog holds the robot ``watchdog_s`` after the last fresh command;
    * ``estop`` latches until ``enable``; home and reset are refused while e-stopped;
    * oversized, unauthenticated, malformed, wrong-version, stale (a command answering a state
      older than the watchdog, or not newer than the last), foreign-session and non-controller
      messages are dropped and counted in :attr:`counters`; a control request always gets a
      reply, an error one if it was bad;
    * a driver exception e-stops the robot and is reported in status (``last_error``).

    Use as a context manager (or :meth:`start` / :meth:`close`).

    Args:
        driver: The robot.
        host: Interface to bind: 127.0.0.1 unless told otherwise.
        port: Base port N (state N, commands N+1, control N+2); 0 picks free ports, see
            :attr:`endpoint`.
        key: Shared key; every message must then carry its HMAC-SHA256 tag. Required on a
            non-loopback ``host`` unless ``insecure``.
        insecure: Allow a non-loopback ``host`` without a key.
        watchdog_s: Watchdog [s]; also the oldest state a command may answer.
    """

    def __init__(
        self,
        driver: RobotDriver,
        host: str = DEFAULT_HOST,
        port: int = DEFAULT_PORT,
        key: bytes | str | None = None,
        insecure: bool = False,
        watchdog_s: float = WATCHDOG_S,
    ) -> None:
        if not is_loopback(host) and key is None and not insecure:
            raise ValueError(
                f"binding {host!r} exposes the robot beyond this machine: pass a shared key "
                "(key=...) or insecure=True"
            )
        if not watchdog_s > 0:
            raise ValueError(f"watchdog_s must be > 0, got {watchdog_s!r}")
        if not driver.rate_hz > 0:
            raise ValueError(f"driver.rate_hz must be > 0, got {driver.rate_hz!r}")
        self.driver = driver
        self.watchdog_s = float(watchdog_s)
        self._codec = Codec(key)
        self._limits = driver.limits
        self._period_ns = round(1e9 / driver.rate_hz)
        self._watchdog_ns = round(watchdog_s * 1e9)
        self._max_age = max(1, round(watchdog_s * driver.rate_hz))
        self.session = new_session()
        """Random id of this server instance (32 hex characters); a new one tells clients the
        server restarted, and nothing recorded under an old one is accepted."""
        self._clients = ClientTable(self.session)
        self._controller = ""
        self._pending: CommandMessage | None = None
        self._applied_this_cycle = False
        self.counters: Counter[str] = Counter()
        """Events and rejections by name (also in the status reply); see docs/hardware.md."""
        self.last_error: str | None = None
        self._latencies_ns: deque[int] = deque(maxlen=_LATENCY_SAMPLES)
        self._published_ns = [0] * _PUBLISH_RING
        self._seq = 0
        self._q: np.ndarray | None = None
        self._enabled = False
        self._estopped = False
        self._holding = True
        self._cmd_state_seq = 0
        self._last_fresh_ns = 0
        self._episode = 0
        self._op_id = 0
        self._op_done = 0
        self._op_error: str | None = None
        self._op_result: dict[str, Any] = {}
        self._worker: threading.Thread | None = None
        self._worker_report: tuple[int, str, dict[str, Any], str | None] | None = None
        self._stop = threading.Event()
        self._sockets = ServerSockets(host, port)
        self._thread = threading.Thread(target=self._run, name="RobotServer", daemon=True)

    # ------------------------------------------------------------------ lifecycle
    @property
    def endpoint(self) -> str:
        """``tcp://HOST:N``, the base endpoint clients connect to."""
        return str(self._sockets.endpoints)

    @property
    def mode(self) -> str:
        """``"estop"``, ``"busy"`` (home/reset running), ``"enabled"`` or ``"disabled"``."""
        if self._estopped:
            return "estop"
        if self._worker is not None:
            return "busy"
        return "enabled" if self._enabled else "disabled"

    def start(self) -> RobotServer:
        """Start the loop thread (once)."""
        self._thread.start()
        return self

    def close(self, timeout_s: float = 2.0) -> None:
        """Stop the loop, wait up to ``timeout_s`` [s] for it and any worker, close the sockets.

        The driver is not closed (its owner closes it).
        """
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout_s)
        worker = self._worker
        if worker is not None:
            worker.join(timeout_s)
        if self._thread.is_alive():
            logger.warning(
                "RobotServer loop did not stop within %.1f s; sockets left open", timeout_s
            )
            return
        self._sockets.close()

    def __enter__(self) -> RobotServer:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ------------------------------------------------------------------ loop
    def _run(self) -> None:
        next_ns = time.monotonic_ns()
        while not self._stop.is_set():
            self._serve_until(next_ns)
            if self._worker is not None:
                self._collect_operation()
            if self._worker is None:
                self._cycle()
            next_ns += self._period_ns
            behind = time.monotonic_ns() - next_ns
            if behind > self._period_ns:  # fell behind (a stall): skip cycles, never burst
                skipped = behind // self._period_ns
                self.counters["overrun_cycles"] += skipped
                next_ns += skipped * self._period_ns

    def _serve_until(self, deadline_ns: int) -> None:
        """Handle commands and requests as they arrive until ``deadline_ns``; run the watchdog."""
        while not self._stop.is_set():
            now = time.monotonic_ns()
            self._check_watchdog(now)
            wait = deadline_ns - now
            if wait <= 0:
                return
            if self._streaming:
                wait = min(wait, max(0, self._last_fresh_ns + self._watchdog_ns - now))
            if wait >= 1_000_000:
                has_command, has_request = self._sockets.poll(wait // 1_000_000)
            else:
                has_command, has_request = self._sockets.poll(0)
                if not (has_command or has_request):
                    time.sleep(min(wait, _SHORT_SLEEP_NS) / 1e9)
            if has_command:
                for parts in self._sockets.commands(_COMMAND_BATCH):
                    self._on_command(parts, time.monotonic_ns())
            if has_request:
                self._sockets.reply(self._on_request(self._sockets.request()))

    @property
    def _streaming(self) -> bool:
        """Enabled and moving under fresh commands (the watchdog is armed)."""
        return self.mode == "enabled" and not self._holding

    def _check_watchdog(self, now_ns: int) -> None:
        if self._streaming and now_ns - self._last_fresh_ns >= self._watchdog_ns:
            self.counters["watchdog_holds"] += 1
            self._hold()

    def _cycle(self) -> None:
        """Apply a coalesced command, read the driver, account for the cycle, publish."""
        pending, self._pending = self._pending, None
        if pending is not None and self.mode == "enabled":
            self._apply(pending)
        try:
            robot = self.driver.read_state()
        except Exception as exc:
            self._fault("read_state", exc)
            return
        if self._streaming:
            self.counters["streaming_cycles"] += 1
            if self._cmd_state_seq < self._seq:
                self.counters["missed_cycles"] += 1
        self._q = robot.qpos
        self._seq += 1
        message = StateMessage(
            session=self.session,
            seq=self._seq,
            mode=self.mode,
            holding=self._holding,
            episode=self._episode,
            cmd_state_seq=self._cmd_state_seq,
            controller=self._controller,
            robot=robot,
        )
        try:  # what the driver reported must be valid protocol (finite, short metrics)
            frame = self._codec.encode(message, check=True)
        except ProtocolError as exc:
            self._seq -= 1
            self._fault("read_state", exc)
            return
        self._published_ns[self._seq % _PUBLISH_RING] = time.monotonic_ns()
        self._applied_this_cycle = False
        self._sockets.publish(frame)

    # ------------------------------------------------------------------ driver calls
    def _hold(self) -> None:
        self._holding = True
        try:
            self.driver.hold()
        except Exception as exc:
            self._fault("hold", exc)

    def _fault(self, where: str, exc: Exception) -> None:
        """A driver call failed: e-stop, and keep the error for status (logged once per e-stop,
        as a failing read_state fails every cycle)."""
        if not self._estopped:
            logger.error("driver.%s failed: %r; e-stopping", where, exc)
        self.last_error = f"driver.{where} failed: {exc!r}"
        self.counters["driver_errors"] += 1
        self._estop()

    def _estop(self) -> None:
        self._estopped = True
        self._enabled = False
        self._holding = True
        self._pending = None
        try:
            self.driver.estop()
        except Exception as exc:
            logger.error("driver.estop failed: %r", exc)
            self.last_error = f"driver.estop failed: {exc!r}"

    # ------------------------------------------------------------------ commands
    def _reject(self, reason: str) -> None:
        self.counters[f"rejected_{reason}"] += 1

    def _on_command(self, parts: list[bytes], now_ns: int) -> None:
        """Check a command in the documented order; accept it or count why not."""
        try:
            command = self._codec.decode(single_frame(parts), CommandMessage)
        except ProtocolError as exc:
            self._reject(exc.reason)
            return
        if command.session != self.session:
            self._reject("wrong_session")
            return
        if command.client != self._controller:
            self._reject("not_controller")
            return
        if self._clients.check(command.session, command.client, command.seq, True) is not None:
            self._reject("replayed")
            return
        if self.mode != "enabled":
            self.counters["ignored_not_enabled"] += 1
            return
        if not 0 <= self._seq - command.state_seq <= self._max_age:
            self._reject("stale")
            return
        self._last_fresh_ns = now_ns
        self.counters["commands_accepted"] += 1
        self._latencies_ns.append(now_ns - self._published_ns[command.state_seq % _PUBLISH_RING])
        if self._applied_this_cycle:  # a second command within one period: latest wins
            if self._pending is not None:
                self.counters["commands_coalesced"] += 1
            self._pending = command
        else:
            self._apply(command)

    def _apply(self, command: CommandMessage) -> None:
        """Hand a fresh command to the driver (clamped), or hold for a ``hold`` command."""
        self._applied_this_cycle = True
        self._cmd_state_seq = command.state_seq
        if command.hold:
            if not self._holding:
                self._hold()
            return
        qdot = clamp_command(command.qdot, self._q, self._limits, self._period_ns / 1e9)
        if not np.array_equal(qdot, command.qdot):
            self.counters["commands_clamped"] += 1
        self._holding = False
        try:
            self.driver.command(qdot, command.lift)
        except Exception as exc:
            self._fault("command", exc)

    # ------------------------------------------------------------------ control
    def _on_request(self, parts: list[bytes]) -> bytes:
        """The reply frame to a request frame (an error reply when the request is refused)."""
        try:
            request = self._codec.decode(single_frame(parts), Request)
        except ProtocolError as exc:
            self._reject(exc.reason)
            return self._reply(0, "", None, (exc.reason, f"rejected ({exc.reason}): {exc}"))
        if request.op != "estop":  # a stop is never refused (a replayed one can only stop)
            refusal = self._clients.check(request.session, request.client, request.seq, False)
            if refusal is None and request.op in _CONTROLLER_OPS:
                if request.client != self._controller:
                    refusal = ("not_controller", ERRORS["not_controller"])
            if refusal is not None:
                if request.session == "":  # a client learning the session: not an attack
                    self.counters["session_probes"] += 1
                else:
                    self._reject(refusal[0])
                return self._reply(request.id, request.op, None, refusal)
        try:
            data = getattr(self, f"_op_{request.op}")(request)
        except _Refused as exc:
            self.counters[f"refused_{exc.reason}"] += 1
            return self._reply(request.id, request.op, None, (exc.reason, str(exc)))
        return self._reply(request.id, request.op, data, None)

    def _reply(
        self, rid: int, op: str, data: dict | None, refusal: tuple[str, str] | None
    ) -> bytes:
        reason, error = refusal if refusal is not None else (None, None)
        error = None if error is None else error[:MAX_ERROR]
        reply = Reply(
            rid, op, data is not None, error, reason, self.session, self.mode, self._episode,
            data or {},
        )  # fmt: skip
        return self._codec.encode(reply)

    def _refuse_if_busy(self) -> None:
        if self._worker is not None:
            raise _Refused("busy", ERRORS["busy"])

    def _op_hello(self, request: Request) -> dict[str, Any]:
        """Make the caller the controlling client; the robot holds if another one was moving
        it (that client's commands are refused from now on)."""
        if request.client != self._controller:
            self._controller = request.client
            self._pending = None
            self.counters["control_changes"] += 1
            if not self._holding:
                self._hold()
        limits = self._limits
        return {
            "protocol": PROTOCOL_VERSION,
            "client": request.client,
            "seq": self._seq,
            "driver": self.driver.name,
            "rate_hz": float(self.driver.rate_hz),
            "watchdog_s": self.watchdog_s,
            "max_state_age": self._max_age,
            "joints": list(JOINTS),
            "q_min": limits.q_min.tolist(),
            "q_max": limits.q_max.tolist(),
            "v_max": limits.v_max.tolist(),
            "keyed": self._codec.key is not None,
        }

    def _op_enable(self, request: Request) -> dict[str, Any]:
        self._refuse_if_busy()
        try:
            self.driver.enable()
        except Exception as exc:
            self._fault("enable", exc)
            raise _Refused("driver_error", self.last_error) from None
        self._estopped = False
        self._enabled = True
        self._holding = True  # until the first fresh command
        return {}

    def _op_disable(self, request: Request) -> dict[str, Any]:
        self._refuse_if_busy()
        self._enabled = False
        self._pending = None
        self._hold()
        return {}

    def _op_estop(self, request: Request) -> dict[str, Any]:
        self.counters["estops"] += 1
        self._estop()
        return {}

    def _op_home(self, request: Request) -> dict[str, Any]:
        return self._start_operation("home", None)

    def _op_reset(self, request: Request) -> dict[str, Any]:
        return self._start_operation("reset", request.args["seed"])

    def _op_status(self, request: Request) -> dict[str, Any]:
        data = {
            "busy": self._worker is not None,
            "op_done": self._op_done,
            "op_error": self._op_error,
            "op_result": self._op_result,
            "seq": self._seq,
            "holding": self._holding,
            "controller": self._controller,
            "last_error": self.last_error,
            "counters": dict(self.counters),
            "latency_ms": self.latency_summary_ms(),
        }
        if request.args["clear_stats"]:
            self.counters.clear()
            self._latencies_ns.clear()
        return data

    def latency_summary_ms(self) -> dict[str, float]:
        """State-to-command latency [ms] over the kept samples: from a state's publication to
        the arrival of the command answering it. Keys count, p50, p99, max, mean."""
        if not self._latencies_ns:
            return {"count": 0}
        a = np.array(self._latencies_ns) / 1e6
        p50, p99 = np.percentile(a, [50, 99])
        return {
            "count": len(a),
            "p50": float(p50),
            "p99": float(p99),
            "max": float(a.max()),
            "mean": float(a.mean()),
        }

    # ------------------------------------------------------------------ home / reset worker
    def _start_operation(self, op: str, seed: int | None) -> dict[str, Any]:
        if self._estopped:
            raise _Refused("estopped", ERRORS["estopped"])
        self._refuse_if_busy()
        self._enabled = False
        self._holding = True
        self._op_id += 1
        self._worker = threading.Thread(
            target=self._operate,
            args=(self._op_id, op, seed),
            name=f"RobotServer-{op}",
            daemon=True,
        )
        self._worker.start()
        return {"op_id": self._op_id}

    def _operate(self, op_id: int, op: str, seed: int | None) -> None:
        """Worker thread: the driver's blocking home or reset."""
        try:
            result = self.driver.home() if op == "home" else self.driver.reset(seed)
            report = (op_id, op, dict(result or {}), None)
        except Exception as exc:
            logger.error("driver.%s failed: %r", op, exc)
            report = (op_id, op, {}, f"driver.{op} failed: {exc!r}")
        self._worker_report = report

    def _collect_operation(self) -> None:
        """Loop thread: take the worker's result once it has finished."""
        if self._worker.is_alive():
            return
        self._worker.join()
        self._worker = None
        op_id, op, result, error = self._worker_report
        self._op_done, self._op_result, self._op_error = op_id, result, error
        if op == "reset" and error is None:
            self._episode += 1
        if error is not None:
            self.counters["driver_errors"] += 1
            self.last_error = error
