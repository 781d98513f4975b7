"""The protocol's ZeroMQ sockets: three channels on consecutive TCP ports, loopback by default.

Endpoint ``tcp://HOST:N`` names the base port; the channels are

=========  ======  =========================  ==================================
port       server  client                     carries
=========  ======  =========================  ==================================
N          PUB     SUB                        state stream (200 Hz)
N + 1      PULL    PUSH                       commands
N + 2      REP     REQ                        control requests and replies
=========  ======  =========================  ==================================

Sockets here move bytes only; what the bytes mean is :mod:`reflex_envs.hardware.protocol`'s.
Each side owns its own ``zmq.Context`` and closes every socket with zero linger.
"""

from __future__ import annotations

import ipaddress
from dataclasses import dataclass

import zmq

from reflex_envs.hardware.errors import ProtocolError, RobotConnectionError

DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 5555
DEFAULT_ENDPOINT = f"tcp://{DEFAULT_HOST}:{DEFAULT_PORT}"
HARD_MAX_BYTES = 1 << 20
"""libzmq's own frame limit (ZMQ_MAXMSGSIZE) on every receiving socket [bytes]: a peer that
sends more is disconnected before Python sees it (the protocol's limit is much lower)."""
_PORT_TRIES = 50
_DRAIN_LIMIT = 1000
"""Most frames taken off a socket per drain (bounds the work of one call)."""


@dataclass(frozen=True)
class Endpoints:
    """The three channel addresses derived from ``tcp://host:port`` (``port`` is the base N)."""

    host: str
    port: int

    @classmethod
    def parse(cls, endpoint: str) -> Endpoints:
        """``tcp://HOST:N`` -> Endpoints; ValueError for anything else."""
        prefix = "tcp://"
        host, _, port = endpoint.removeprefix(prefix).rpartition(":")
        if not endpoint.startswith(prefix) or not host or not port.isdigit():
            raise ValueError(f"endpoint must look like tcp://127.0.0.1:5555, got {endpoint!r}")
        if not 0 < int(port) <= 65533:
            raise ValueError(f"base port must be in 1..65533 (it uses N..N+2), got {port}")
        return cls(host, int(port))

    def _at(self, offset: int) -> str:
        return f"tcp://{self.host}:{self.port + offset}"

    @property
    def state(self) -> str:
        return self._at(0)

    @property
    def command(self) -> str:
        return self._at(1)

    @property
    def control(self) -> str:
        return self._at(2)

    def __str__(self) -> str:
        return self.state


def is_loopback(host: str) -> bool:
    """Whether ``host`` is a loopback address (127.0.0.0/8, ::1) or ``localhost``."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def single_frame(parts: list[bytes]) -> bytes:
    """The one frame of a message; a multipart message is malformed protocol."""
    if len(parts) != 1:
        raise ProtocolError("malformed", f"a message is one frame, got {len(parts)}")
    return parts[0]


def _socket(context: zmq.Context, kind: int, receives: bool) -> zmq.Socket:
    sock = context.socket(kind)
    sock.setsockopt(zmq.LINGER, 0)
    if receives:
        sock.setsockopt(zmq.MAXMSGSIZE, HARD_MAX_BYTES)
    return sock


class ServerSockets:
    """The server's PUB, PULL and REP sockets, bound on ``host`` at ports N, N+1, N+2.

    ``port=0`` picks a free base port (three consecutive free ports); :attr:`endpoints` says
    which. Use from one thread at a time.
    """

    def __init__(self, host: str, port: int) -> None:
        self._context = zmq.Context()
        try:
            self._bind(host, port)
        except BaseException:
            self._context.term()
            raise
        self._poller = zmq.Poller()
        self._poller.register(self._pull, zmq.POLLIN)
        self._poller.register(self._rep, zmq.POLLIN)
        self._control_poller = zmq.Poller()
        self._control_poller.register(self._rep, zmq.POLLIN)

    def _bind(self, host: str, port: int) -> None:
        for _ in range(_PORT_TRIES if port == 0 else 1):
            self._pub = _socket(self._context, zmq.PUB, receives=False)
            self._pull = _socket(self._context, zmq.PULL, receives=True)
            self._rep = _socket(self._context, zmq.REP, receives=True)
            self._pub.setsockopt(zmq.SNDHWM, 100)
            self._pull.setsockopt(zmq.RCVHWM, 100)
            try:
                base = port or self._pub.bind_to_random_port(
                    f"tcp://{host}", min_port=20000, max_port=65000
                )
                endpoints = Endpoints(host, base)
                if port:
                    self._pub.bind(endpoints.state)
                self._pull.bind(endpoints.command)
                self._rep.bind(endpoints.control)
            except zmq.ZMQError as exc:
                for sock in (self._pub, self._pull, self._rep):
                    sock.close(0)
                error = exc
                continue
            self.endpoints = endpoints
            return
        raise OSError(f"cannot bind tcp://{host}:{port or '<free>'}..+2: {error}")

    def poll(self, timeout_ms: int, commands: bool = True) -> tuple[bool, bool]:
        """Wait up to ``timeout_ms`` [ms] for a request (and, if ``commands``, a command);
        returns (a command is waiting, a request is waiting)."""
        ready = dict((self._poller if commands else self._control_poller).poll(timeout_ms))
        return self._pull in ready, self._rep in ready

    def publish(self, frame: bytes) -> None:
        """Send a state; dropped (never blocks) where a subscriber's queue is full."""
        try:
            self._pub.send(frame, zmq.NOBLOCK)
        except zmq.Again:
            pass

    def commands(self, limit: int = _DRAIN_LIMIT) -> list[list[bytes]]:
        """The command messages waiting (up to ``limit``), oldest first, without blocking."""
        messages = []
        for _ in range(limit):
            try:
                messages.append(self._pull.recv_multipart(zmq.NOBLOCK))
            except zmq.Again:
                break
        return messages

    def request(self) -> list[bytes]:
        """The waiting control request (call after :meth:`poll` said one is ready)."""
        return self._rep.recv_multipart(zmq.NOBLOCK)

    def reply(self, frame: bytes) -> None:
        """Answer the request just received (REP: exactly one reply per request)."""
        self._rep.send(frame)

    def close(self) -> None:
        for sock in (self._pub, self._pull, self._rep):
            sock.close(0)
        self._context.term()


class ClientSockets:
    """The client's SUB, PUSH and REQ sockets, connected to a server's :class:`Endpoints`.

    ``command_queue``: commands the PUSH socket holds for the server (SNDHWM) before
    :meth:`send_command` refuses more (10: a client never runs far ahead of the robot).

    Connecting needs no server: ZeroMQ connects (and reconnects) in the background, so liveness
    is judged by timeouts. Use from one thread at a time.
    """

    def __init__(self, endpoints: Endpoints, command_queue: int = 10) -> None:
        self.endpoints = endpoints
        self._context = zmq.Context()
        self._sub = _socket(self._context, zmq.SUB, receives=True)
        self._sub.setsockopt(zmq.RCVHWM, 1000)
        self._sub.setsockopt(zmq.SUBSCRIBE, b"")
        self._sub.connect(endpoints.state)
        self._push = _socket(self._context, zmq.PUSH, receives=False)
        self._push.setsockopt(zmq.SNDHWM, command_queue)
        self._push.setsockopt(zmq.IMMEDIATE, 1)  # queue nothing for a server not connected
        self._push.connect(endpoints.command)
        self._req = self._new_req()

    def _new_req(self) -> zmq.Socket:
        req = _socket(self._context, zmq.REQ, receives=True)
        req.connect(self.endpoints.control)
        return req

    def state_frames(self, timeout_s: float) -> list[list[bytes]]:
        """Every state message waiting, oldest first, waiting up to ``timeout_s`` [s] for one."""
        if not self._sub.poll(max(0, round(timeout_s * 1000)), zmq.POLLIN):
            return []
        messages = []
        for _ in range(_DRAIN_LIMIT):
            try:
                messages.append(self._sub.recv_multipart(zmq.NOBLOCK))
            except zmq.Again:
                break
        return messages

    def send_command(self, frame: bytes | list[bytes]) -> bool:
        """Queue a command (one frame; a list is sent as a multipart message, for checks that
        break the protocol) without blocking; False when no server connection can take it."""
        try:
            self._push.send_multipart(frame if isinstance(frame, list) else [frame], zmq.NOBLOCK)
        except zmq.Again:
            return False
        return True

    def request(self, frame: bytes, timeout_s: float) -> list[bytes]:
        """Send a control request and wait up to ``timeout_s`` [s] for the reply.

        Raises :class:`RobotConnectionError` on timeout (the REQ socket is then replaced, as a
        REQ socket that lost its reply cannot send again).
        """
        self._req.send(frame)
        if self._req.poll(max(1, round(timeout_s * 1000)), zmq.POLLIN):
            return self._req.recv_multipart()
        self._req.close(0)
        self._req = self._new_req()
        raise RobotConnectionError(
            f"no reply from {self.endpoints.control} within {timeout_s:g} s: "
            "is the robot server running?"
        )

    def close(self) -> None:
        for sock in (self._sub, self._push, self._req):
            sock.close(0)
        self._context.term()
