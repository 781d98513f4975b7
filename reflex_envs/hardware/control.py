"""The control channel of :class:`~reflex_envs.hardware.server.RobotServer`: the requests.

Each request is checked (decoded, bound to the session and a fresh client seq, made by the
controller where it must be) and then served by its ``_op_<op>`` method; ``home`` and ``reset``
start the driver's blocking call on a :class:`DriverOperation` worker.
"""

from __future__ import annotations

from collections import Counter
from typing import Any

from reflex_envs.hardware.binding import ERRORS as BINDING_ERRORS
from reflex_envs.hardware.binding import ClientTable
from reflex_envs.hardware.driver import RobotDriver
from reflex_envs.hardware.errors import ProtocolError
from reflex_envs.hardware.operation import DriverOperation
from reflex_envs.hardware.protocol import Codec, CommandMessage, Reply, Request
from reflex_envs.hardware.stats import LatencyRecorder
from reflex_envs.hardware.transport import single_frame
from reflex_envs.hardware.wire import MAX_ERROR, PROTOCOL_VERSION
from reflex_envs.sim.robot import JOINTS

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


class ControlRequests:
    """The request handling of :class:`~reflex_envs.hardware.server.RobotServer` (a mixin:
    the server owns the state named below and provides ``_hold``, ``_fault``, ``_estop``,
    ``_reject`` and ``latency_summary_ms``)."""

    driver: RobotDriver
    session: str
    watchdog_s: float
    counters: Counter[str]
    last_error: str | None
    _codec: Codec
    _clients: ClientTable
    _controller: str
    _pending: CommandMessage | None
    _operation: DriverOperation
    _latency: LatencyRecorder
    _enabled: bool
    _estopped: bool
    _holding: bool
    _episode: int
    _seq: int
    _max_age: int
    mode: str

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
        if self._operation.busy:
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
        self._pending = None
        self._hold()  # until the first fresh command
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
            "busy": self._operation.busy,
            "op_done": self._operation.done,
            "op_error": self._operation.error,
            "op_result": self._operation.result,
            "seq": self._seq,
            "holding": self._holding,
            "controller": self._controller,
            "last_error": self.last_error,
            "counters": dict(self.counters),
            "latency_ms": self.latency_summary_ms(),
        }
        if request.args["clear_stats"]:
            self.counters.clear()
            self._latency.clear()
        return data

    # ------------------------------------------------------------------ home / reset worker
    def _start_operation(self, op: str, seed: int | None) -> dict[str, Any]:
        if self._estopped:
            raise _Refused("estopped", ERRORS["estopped"])
        self._refuse_if_busy()
        self._enabled = False
        self._holding = True
        self._pending = None
        call = self.driver.home if op == "home" else lambda: self.driver.reset(seed)
        return {"op_id": self._operation.start(op, call)}

    def _collect_operation(self) -> None:
        """Loop thread: take the worker's result once it has finished."""
        finished = self._operation.collect()
        if finished is None:
            return
        op, error = finished
        if op == "reset" and error is None:
            self._episode += 1
        if error is not None:
            self.counters["driver_errors"] += 1
            self.last_error = error

