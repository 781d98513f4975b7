"""RobotClient: one connection to a RobotServer (control requests, commands, the state stream)."""

from __future__ import annotations

import secrets
import time
from collections import Counter
from typing import Any

import numpy as np

from reflex_envs.checks import check_positive
from reflex_envs.hardware.errors import ProtocolError, RobotCommandError, RobotConnectionError
from reflex_envs.hardware.protocol import (
    Codec,
    CommandMessage,
    Reply,
    Request,
    StateMessage,
    reply_data,
)
from reflex_envs.hardware.transport import DEFAULT_ENDPOINT, ClientSockets, Endpoints, single_frame
from reflex_envs.hardware.wire import HelloData, OperationData, StatusData

_POLL_INTERVAL_S = 0.01
"""Pause between status requests while waiting for a home or reset to finish [s]."""


class RobotClient:
    """A connection to a :class:`~reflex_envs.hardware.server.RobotServer`.

    Call :meth:`hello` first: it checks the protocol version, learns the server's session and
    makes this client the one whose commands the server applies. Every wait is bounded:

    * no state, or no reply to a request, within ``timeout_s`` raises
      :class:`RobotConnectionError` (the server died or stalled);
    * a state or reply from another session (the server restarted) raises
      :class:`RobotConnectionError` at once; :meth:`hello` again to adopt the new session;
    * a refused request (e-stopped, busy, driver failure) raises :class:`RobotCommandError`;
    * an invalid message from the server raises :class:`ProtocolError` for replies and is
      dropped and counted in :attr:`counters` for states.

    Args:
        endpoint: ``tcp://HOST:N`` of the server (state N, commands N+1, control N+2).
        key: The server's shared key, if it has one (str or bytes).
        timeout_s: Longest wait for a state or a reply [s].
        busy_timeout_s: Longest wait for a home or reset to finish [s] (liveness is still
            checked every ``timeout_s``).
    """

    def __init__(
        self,
        endpoint: str = DEFAULT_ENDPOINT,
        key: bytes | str | None = None,
        timeout_s: float = 0.5,
        busy_timeout_s: float = 60.0,
    ) -> None:
        self.timeout_s = check_positive("timeout_s", timeout_s)
        self.busy_timeout_s = check_positive("busy_timeout_s", busy_timeout_s)
        if not isinstance(endpoint, str):
            raise TypeError(f"endpoint must be a string like {DEFAULT_ENDPOINT}, got {endpoint!r}")
        self.endpoints = Endpoints.parse(endpoint)
        self._codec = Codec(key)
        self._sockets = ClientSockets(self.endpoints)
        self.session: str | None = None
        """The server session adopted by the last :meth:`hello`."""
        self.server_info: dict[str, Any] = {}
        """The hello reply's data: protocol, driver, rate_hz, watchdog_s, joints, limits."""
        self.episode = 0
        """The server's episode count, as of the last reply."""
        self.counters: Counter[str] = Counter()
        """States dropped as invalid (``rejected_<reason>``) and commands not sent."""
        self.client_id = secrets.token_hex(8)
        """This client's id: sent with every request and command, and in each state as the
        ``controller`` once this client's hello has taken control."""
        self._hello_seq: int | None = None
        self._seq = 0
        self._cmd_seq = 0
        self._request_id = 0

    # ------------------------------------------------------------------ control
    def hello(self) -> dict[str, Any]:
        """Connect: adopt the server's session and take control. Returns :attr:`server_info`.

        A hello for a session the server does not have (the first one, or after a restart) is
        refused with the server's session in the reply (``wrong_session``, no effect); the hello
        is then sent again bound to it.
        """
        self._hello_seq = None
        reply = self._request("hello")
        hello = reply_data(reply, HelloData)
        if hello.client != self.client_id:
            raise ProtocolError("malformed", f"hello reply for client {hello.client!r}")
        self._hello_seq = hello.seq
        self.server_info = reply.data
        return reply.data

    def enable(self) -> None:
        """Accept commands (also clears an e-stop); the robot holds until the first command."""
        self._request("enable")

    def disable(self) -> None:
        """Ignore commands and hold."""
        self._request("disable")

    def estop(self) -> None:
        """Emergency stop; latched until :meth:`enable`."""
        self._request("estop")

    def home(self) -> None:
        """Move to the home configuration; returns when the robot is there."""
        self._operate("home", {})

    def reset(self, seed: int | None = None) -> dict[str, Any]:
        """Start a new episode (``seed`` is passed to the driver); returns the driver's metadata
        when it is ready. The robot is left disabled: :meth:`enable` next."""
        return self._operate("reset", {"seed": seed})

    def status(self, clear_stats: bool = False) -> dict[str, Any]:
        """The server's status: mode, busy, counters, latency_ms, last_error (docs/hardware.md).

        ``clear_stats`` clears the server's counters and latency samples after this reply.
        """
        reply = self._request("status", {"clear_stats": clear_stats})
        reply_data(reply, StatusData)
        return {"mode": reply.mode, "episode": reply.episode, **reply.data}

    def displaced(self, state: StateMessage) -> str | None:
        """Why this client no longer controls the robot, as of ``state`` (None: it does).

        States sampled before this client's hello was served are not judged.
        """
        if self._hello_seq is None or state.seq <= self._hello_seq:
            return None
        if state.controller == self.client_id:
            return None
        return (
            f"control of the robot at {self.endpoints} was taken by client "
            f"{state.controller!r} (this client is {self.client_id!r}); its commands are "
            "refused: call hello() (env.reset()) to take control back"
        )

    def _request(self, op: str, args: dict[str, Any] | None = None) -> Reply:
        if self.session is None and op != "hello":
            raise RuntimeError("call hello() before other requests")
        reply = self._exchange(op, args)
        if op == "hello" and reply.reason == "wrong_session":
            self.session = reply.session  # learnt from the refusal; the request had no effect
            reply = self._exchange(op, args)
        self._check_session(reply.session)
        if not reply.ok:
            raise RobotCommandError(f"{op} refused by the robot server: {reply.error}")
        if reply.id != self._request_id:
            raise ProtocolError("malformed", f"reply #{reply.id} to request #{self._request_id}")
        self.episode = reply.episode
        return reply

    def _exchange(self, op: str, args: dict[str, Any] | None) -> Reply:
        """One request bound to the known session (or "") and the next seq; the reply."""
        self._request_id += 1
        self._seq += 1
        request = Request(
            self._request_id, op, self.session or "", self.client_id, self._seq, args
        )
        parts = self._sockets.request(self._codec.encode(request), self.timeout_s)
        return self._codec.decode(single_frame(parts), Reply)

    def _operate(self, op: str, args: dict[str, Any]) -> dict[str, Any]:
        """Start a home or reset and poll status until it has finished."""
        op_id = reply_data(self._request(op, args), OperationData).op_id
        deadline = time.monotonic() + self.busy_timeout_s
        while True:
            status = reply_data(self._request("status"), StatusData)
            if status.op_done >= op_id:
                if status.op_error is not None:
                    raise RobotCommandError(f"{op} failed on the robot server: {status.op_error}")
                return dict(status.op_result)
            if time.monotonic() > deadline:
                raise RobotCommandError(f"{op} did not finish within {self.busy_timeout_s:g} s")
            time.sleep(_POLL_INTERVAL_S)

    def _check_session(self, session: str) -> None:
        if self.session is not None and session != self.session:
            raise RobotConnectionError(
                f"the robot server at {self.endpoints} restarted (session {self.session} -> "
                f"{session}); call hello() (env.reset()) to reconnect"
            )

    # ------------------------------------------------------------------ streaming
    def send_command(
        self, qdot: np.ndarray, state_seq: int, lift: bool = False, hold: bool = False
    ) -> bool:
        """Send joint velocities ``qdot`` [rad/s], (15,), answering state ``state_seq``.

        Never blocks; returns False (and counts ``commands_dropped``) when no server takes it.
        """
        if self.session is None:
            raise RuntimeError("call hello() before sending commands")
        self._cmd_seq += 1
        command = CommandMessage(
            session=self.session,
            client=self.client_id,
            seq=self._cmd_seq,
            state_seq=state_seq,
            qdot=np.asarray(qdot, dtype=np.float64),
            lift=lift,
            hold=hold,
        )
        sent = self._sockets.send_command(self._codec.encode(command))
        if not sent:
            self.counters["commands_dropped"] += 1
        return sent

    def wait_state(self, after_seq: int = 0) -> StateMessage:
        """The newest state with ``seq > after_seq``, waiting up to ``timeout_s`` for one.

        Older queued states are skipped (their number shows as a gap in ``seq``).
        """
        if self.session is None:
            raise RuntimeError("call hello() before reading states")
        deadline = time.monotonic() + self.timeout_s
        while (remaining := deadline - time.monotonic()) > 0:
            for parts in reversed(self._sockets.state_frames(remaining)):
                try:
                    state = self._codec.decode(single_frame(parts), StateMessage)
                except ProtocolError as exc:
                    self.counters[f"rejected_{exc.reason}"] += 1
                    continue
                self._check_session(state.session)
                if state.seq > after_seq:
                    return state
                break
        raise RobotConnectionError(
            f"no state from {self.endpoints} newer than #{after_seq} within {self.timeout_s:g} s: "
            "the robot server stopped or stalled"
        )

    def close(self) -> None:
        """Close the sockets (the server is not told; its watchdog holds the robot)."""
        self._sockets.close()

    def __enter__(self) -> RobotClient:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

