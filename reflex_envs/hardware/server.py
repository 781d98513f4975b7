"""RobotServer: a RobotDriver behind the protocol, with the safety logic that protects it."""

from __future__ import annotations

import logging
import threading
import time
from collections import Counter

import numpy as np

from reflex_envs.hardware.binding import ClientTable, new_session
from reflex_envs.hardware.control import ControlRequests
from reflex_envs.hardware.driver import RobotDriver
from reflex_envs.hardware.errors import ProtocolError
from reflex_envs.hardware.operation import DriverOperation
from reflex_envs.hardware.protocol import (
    Codec,
    CommandMessage,
    StateMessage,
)
from reflex_envs.hardware.safety import clamp_command
from reflex_envs.hardware.stats import LatencyRecorder
from reflex_envs.hardware.transport import (
    DEFAULT_HOST,
    DEFAULT_PORT,
    ServerSockets,
    is_loopback,
    single_frame,
)

logger = logging.getLogger(__name__)

WATCHDOG_S = 0.05
"""Default watchdog [s]: the robot holds this long after the last fresh command."""
_SHORT_SLEEP_NS = 200_000
"""Longest sleep [ns] in the last millisecond before a cycle (ZeroMQ polls in whole ms)."""
_COMMAND_DRAIN = 256
"""Most commands read at once (more than the command socket queues: its RCVHWM is 100)."""


class RobotServer(ControlRequests):
    """Serves a :class:`RobotDriver` over the protocol of docs/hardware.md, from one thread.

    The loop runs at ``driver.rate_hz``. Each cycle it reads the driver's state and publishes
    it; between cycles it takes commands as they arrive and answers control requests. ``home``
    and ``reset`` run on a worker thread (mode ``"busy"``: no states, no commands, status and
    e-stop still answered). Safety is enforced here, not by clients:

    * every command is clamped to the driver's velocity limits and so that one period of it
      keeps each joint inside its position limits (:func:`clamp_command`);
    * a watchdog holds the robot ``watchdog_s`` after the last fresh command;
    * ``estop`` latches until ``enable``; home and reset are refused while e-stopped;
    * every request and command is bound to this instance's random :attr:`session` and to a
      strictly increasing per-client ``seq`` (:mod:`~reflex_envs.hardware.binding`): replays
      are refused, also after a restart; only the controller (the last hello) moves the robot;
    * commands within one period coalesce (latest wins); oversized, unauthenticated, malformed,
      wrong-version, stale, replayed, foreign-session and non-controller messages are dropped
      and counted in :attr:`counters`; a control request always gets a reply;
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
        self._latency = LatencyRecorder()
        self._seq = 0
        self._q: np.ndarray | None = None
        self._enabled = False
        self._estopped = False
        self._holding = True
        self._cmd_state_seq = 0
        self._last_fresh_ns = 0
        self._episode = 0
        self._operation = DriverOperation()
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
        if self._operation.busy:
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
        self._operation.join(timeout_s)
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
            self._take_commands()
            if self._operation.busy:
                self._collect_operation()
            if not self._operation.busy:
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
            # Once this cycle's command is applied, later ones wait for the cycle's end, where
            # the newest wins: a flood costs one read per cycle, not one per command.
            commands = not self._applied_this_cycle
            if wait >= 1_000_000:
                has_command, has_request = self._sockets.poll(wait // 1_000_000, commands)
            else:
                has_command, has_request = self._sockets.poll(0, commands)
                if not (has_command or has_request):
                    time.sleep(min(wait, _SHORT_SLEEP_NS) / 1e9)
            if has_command:
                self._take_commands()
            if has_request:
                self._sockets.reply(self._on_request(self._sockets.request()))

    @property
    def _streaming(self) -> bool:
        """Enabled and moving under fresh commands (the watchdog is armed)."""
        return self.mode == "enabled" and not self._holding

    def _check_watchdog(self, now_ns: int) -> None:
        if self._streaming and now_ns - self._last_fresh_ns >= self._watchdog_ns:
            self._take_commands()  # a fresh one may be waiting (read at the cycle's end)
            if self._streaming and time.monotonic_ns() - self._last_fresh_ns >= self._watchdog_ns:
                self.counters["watchdog_holds"] += 1
                self._hold()

    def _take_commands(self) -> None:
        """The waiting commands, newest first, until one is accepted (latest wins); the older
        ones are dropped unread and counted as coalesced."""
        frames = self._sockets.commands(_COMMAND_DRAIN)
        for i in range(len(frames) - 1, -1, -1):
            if self._on_command(frames[i], time.monotonic_ns()):
                self.counters["commands_coalesced"] += i
                return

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
        self._latency.published(self._seq, time.monotonic_ns())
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

    def _on_command(self, parts: list[bytes], now_ns: int) -> bool:
        """Check a command in the documented order; accept it (True) or count why not."""
        try:
            command = self._codec.decode(single_frame(parts), CommandMessage)
        except ProtocolError as exc:
            self._reject(exc.reason)
            return False
        if command.session != self.session:
            self._reject("wrong_session")
            return False
        if command.client != self._controller:
            self._reject("not_controller")
            return False
        if self._clients.check(command.session, command.client, command.seq, True) is not None:
            self._reject("replayed")
            return False
        if self.mode != "enabled":
            self.counters["ignored_not_enabled"] += 1
            return False
        if not 0 <= self._seq - command.state_seq <= self._max_age:
            self._reject("stale")
            return False
        self._last_fresh_ns = now_ns
        self.counters["commands_accepted"] += 1
        if self._applied_this_cycle:  # a second command within one period: latest wins
            if self._pending is not None:
                self.counters["commands_coalesced"] += 1
            self._pending = command
        else:
            self._latency.answered(command.state_seq, now_ns)
            self._apply(command)
        return True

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

    def latency_summary_ms(self) -> dict[str, float]:
        """State-to-command latency [ms] (:meth:`LatencyRecorder.summary_ms`)."""
        return self._latency.summary_ms()
