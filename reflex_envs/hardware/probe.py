"""A raw protocol peer: builds, records and sends frames exactly as the spec says, for checks.

Unlike :class:`~reflex_envs.hardware.client.RobotClient`, a :class:`Probe` hides nothing: it
returns every reply (refusals included), gives the frames it sent so they can be sent again
(replays), and can send frames that break the protocol. The conformance checker and the tests
use it.
"""

from __future__ import annotations

import secrets
import time
from collections.abc import Callable
from typing import Any

import msgspec
import numpy as np
import zmq

from reflex_envs.hardware.errors import ProtocolError
from reflex_envs.hardware.protocol import (
    Codec,
    CommandMessage,
    Reply,
    Request,
    StateMessage,
    reply_data,
)
from reflex_envs.hardware.transport import ClientSockets, Endpoints, single_frame
from reflex_envs.hardware.wire import MAC_BYTES, StatusData


def until(predicate: Callable[[], bool], timeout_s: float = 2.0) -> bool:
    """Whether ``predicate()`` became true within ``timeout_s`` [s] (checked every 5 ms)."""
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if predicate():
            return True
        time.sleep(0.005)
    return False


class Probe:
    """One peer of a robot server at ``endpoint``: its own client id, seqs and sockets.

    Args:
        endpoint: ``tcp://HOST:N`` of the server.
        key: The shared key, if the server has one.
        timeout_s: Longest wait for a reply or a state [s].
    """

    def __init__(self, endpoint: str, key: bytes | str | None = None, timeout_s: float = 1.0):
        self.endpoints = Endpoints.parse(endpoint)
        self.codec = Codec(key)
        self.timeout_s = timeout_s
        self.client = secrets.token_hex(8)
        self.session = ""
        self.seq = 0
        self.cmd_seq = 0
        self._request_id = 0
        self._sockets = ClientSockets(self.endpoints, command_queue=1000)
        self._context = zmq.Context()

    # ------------------------------------------------------------------ requests
    def request_frame(
        self, op: str, args: dict[str, Any] | None = None, session: str | None = None
    ) -> bytes:
        """A request bound to ``session`` (default: the adopted one) and this probe's next seq."""
        self._request_id += 1
        self.seq += 1
        session = self.session if session is None else session
        return self.codec.encode(
            Request(self._request_id, op, session, self.client, self.seq, args)
        )

    def send(self, frame: bytes | list[bytes]) -> Reply:
        """Send one request (raw bytes, or the parts of a multipart message); the reply."""
        parts = frame if isinstance(frame, list) else [frame]
        sock = self._context.socket(zmq.REQ)
        sock.setsockopt(zmq.LINGER, 0)
        sock.connect(self.endpoints.control)
        try:
            sock.send_multipart(parts)
            if not sock.poll(round(self.timeout_s * 1000)):
                raise TimeoutError(f"no reply from {self.endpoints.control}")
            return self.codec.decode(single_frame(sock.recv_multipart()), Reply)
        finally:
            sock.close(0)

    def call(self, op: str, args: dict[str, Any] | None = None) -> tuple[Reply, bytes]:
        """A bound request and its reply (and the frame, to replay it); a hello first learns
        the session from the server's ``wrong_session`` refusal."""
        frame = self.request_frame(op, args)
        reply = self.send(frame)
        if op == "hello" and reply.reason == "wrong_session":
            self.session = reply.session
            frame = self.request_frame(op, args)
            reply = self.send(frame)
        return reply, frame

    def counters(self) -> dict[str, int]:
        """The server's counters now (a status request)."""
        reply, _ = self.call("status")
        return dict(reply_data(reply, StatusData).counters)

    def status(self) -> StatusData:
        reply, _ = self.call("status")
        return reply_data(reply, StatusData)

    # ------------------------------------------------------------------ commands
    def command_frame(
        self,
        qdot: np.ndarray,
        state_seq: int,
        hold: bool = False,
        lift: bool = False,
        changes: dict[str, Any] | None = None,
    ) -> bytes:
        """A command with this probe's next command seq; ``changes`` replace wire fields (any
        value, valid or not: ``qdot=[True] * 15``, ``session="x"``)."""
        self.cmd_seq += 1
        command = CommandMessage(
            self.session, self.client, self.cmd_seq, state_seq, np.asarray(qdot, float), lift, hold
        )
        wire = command.to_wire()
        if changes:
            wire = msgspec.structs.replace(wire, **changes)
        return self.codec.seal(msgspec.msgpack.encode(wire))

    def push(self, frame: bytes | list[bytes], wait: bool = True) -> bool:
        """Queue a command frame (or multipart parts); False if not taken. With ``wait``, retry
        for up to ``timeout_s`` while the socket's queue is full (a burst of frames)."""
        end = time.monotonic() + (self.timeout_s if wait else 0.0)
        while not self._sockets.send_command(frame):
            if time.monotonic() >= end:
                return False
            time.sleep(0.0005)
        return True

    def as_map(self, frame: bytes) -> dict[str, Any]:
        """The msgpack map of one of this probe's frames (tag removed), to break it by hand."""
        return msgspec.msgpack.decode(frame if self.codec.key is None else frame[:-MAC_BYTES])

    # ------------------------------------------------------------------ states
    def states(self, seconds: float) -> list[tuple[int, StateMessage]]:
        """Every state that arrives within ``seconds`` [s], with its arrival time [ns]."""
        got = []
        end = time.monotonic() + seconds
        while (remaining := end - time.monotonic()) > 0:
            for parts in self._sockets.state_frames(min(remaining, self.timeout_s)):
                arrival = time.monotonic_ns()
                try:
                    got.append((arrival, self.codec.decode(single_frame(parts), StateMessage)))
                except ProtocolError:
                    continue
        return got

    def next_state(self, after_seq: int = 0) -> StateMessage:
        """The newest state with ``seq > after_seq``, waiting up to ``timeout_s``."""
        end = time.monotonic() + self.timeout_s
        while (remaining := end - time.monotonic()) > 0:
            for parts in reversed(self._sockets.state_frames(remaining)):
                try:
                    state = self.codec.decode(single_frame(parts), StateMessage)
                except ProtocolError:
                    continue
                if state.seq > after_seq:
                    return state
                break
        raise TimeoutError(f"no state newer than #{after_seq} within {self.timeout_s} s")

    def waiting_states(self) -> list[StateMessage]:
        """Every valid state already waiting, oldest first, without waiting."""
        got = []
        for parts in self._sockets.state_frames(0.0):
            try:
                got.append(self.codec.decode(single_frame(parts), StateMessage))
            except ProtocolError:
                continue
        return got

    def state_where(
        self, predicate: Callable[[StateMessage], bool], seconds: float
    ) -> StateMessage:
        """The first state satisfying ``predicate`` within ``seconds`` [s], else the last one
        seen (states already in flight when a reply came may predate its effect)."""
        end = time.monotonic() + seconds
        state = self.next_state()
        while not predicate(state) and time.monotonic() < end:
            state = self.next_state(state.seq)
        return state

    def close(self) -> None:
        self._sockets.close()
        self._context.term()

    def __enter__(self) -> Probe:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
