"""Replay protection: every request and command is bound to a server session and a sequence.

A server instance draws a random session id (128 bits) when it starts; every request and
command must carry it, so nothing recorded from an earlier instance is accepted after a restart.
Within a session each client id has two strictly increasing sequences (requests and commands,
counted apart); a message whose ``seq`` is not above the last one accepted from that client is
a replay. With a shared key the HMAC covers the session, client and seq, so they cannot be
edited; without a key the same rules apply but anyone on the host can forge them.
"""

from __future__ import annotations

import secrets

MAX_CLIENTS = 1024
"""Most client ids one server session remembers; further new ids are refused (restart the
server), never forgotten (a forgotten id could be replayed)."""
SESSION_BYTES = 16
"""Random bytes of a session id (sent as 32 hex characters)."""

ERRORS = {
    "wrong_session": "wrong_session: this server's session is {session}; requests and commands "
    "must carry it (every reply and state does)",
    "replayed": "replayed: {what} seq {seq} of client {client!r} is not above its last ({last})",
    "too_many_clients": "too_many_clients: {limit} client ids already seen this session; "
    "restart the server",
}
"""The error strings of the binding checks (``str.format`` fields as named)."""


def new_session() -> str:
    """A fresh random session id: 32 lowercase hex characters."""
    return secrets.token_hex(SESSION_BYTES)


class ClientTable:
    """The last request and command ``seq`` accepted from each client id in one session."""

    def __init__(self, session: str, limit: int = MAX_CLIENTS) -> None:
        self.session = session
        self.limit = limit
        self._last: dict[str, list[int]] = {}

    def check(self, session: str, client: str, seq: int, command: bool) -> tuple[str, str] | None:
        """None (and ``seq`` recorded) if the message is fresh, else (reason, error string).

        Reasons: ``wrong_session``, ``too_many_clients``, ``replayed``.
        """
        if session != self.session:
            return "wrong_session", ERRORS["wrong_session"].format(session=self.session)
        last = self._last.get(client)
        if last is None:
            if len(self._last) >= self.limit:
                return "too_many_clients", ERRORS["too_many_clients"].format(limit=self.limit)
            last = self._last[client] = [0, 0]
        slot = 1 if command else 0
        if seq <= last[slot]:
            what = "command" if command else "request"
            error = ERRORS["replayed"].format(what=what, seq=seq, client=client, last=last[slot])
            return "replayed", error
        last[slot] = seq
        return None
