"""The exceptions of the hardware connection: bad messages, lost servers, refused requests."""

from __future__ import annotations

REJECT_REASONS = ("oversized", "bad_key", "malformed", "wrong_version")
"""Why a message can be rejected on arrival (the server counts each as ``rejected_<reason>``)."""


class ProtocolError(ValueError):
    """A message that is not valid protocol: too big, unauthenticated, malformed, wrong version.

    ``reason`` is one of :data:`REJECT_REASONS`.
    """

    def __init__(self, reason: str, message: str) -> None:
        if reason not in REJECT_REASONS:
            raise ValueError(
                f"unknown reject reason {reason!r}; valid: {', '.join(REJECT_REASONS)}"
            )
        super().__init__(message)
        self.reason = reason


class RobotConnectionError(ConnectionError):
    """The server did not answer in time, died, or restarted (a new session) under the client."""


class RobotCommandError(RuntimeError):
    """The server refused a control request (e-stopped, busy, driver failure) or it failed."""
