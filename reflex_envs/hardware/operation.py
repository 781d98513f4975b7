"""The driver's blocking home and reset, run on a worker thread while the server loop serves."""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable
from typing import Any

import msgspec

from reflex_envs.hardware.wire import Metrics

logger = logging.getLogger(__name__)


class DriverOperation:
    """One home or reset at a time on a worker thread, numbered by ``op_id`` (1, 2, ...).

    The loop thread starts an operation (:meth:`start`) and collects it (:meth:`collect`) once
    the worker has finished; ``done`` / ``error`` / ``result`` describe the last collected one.
    """

    def __init__(self) -> None:
        self.op_id = 0
        self.done = 0
        self.error: str | None = None
        self.result: dict[str, Any] = {}
        self._thread: threading.Thread | None = None
        self._report: tuple[int, str, dict[str, Any], str | None] | None = None

    @property
    def busy(self) -> bool:
        """An operation has started and not been collected."""
        return self._thread is not None

    def start(self, op: str, call: Callable[[], dict[str, Any] | None]) -> int:
        """Run ``call`` (the driver's ``home`` or ``reset``) on a worker; its op_id."""
        self.op_id += 1
        self._thread = threading.Thread(
            target=self._run, args=(self.op_id, op, call), name=f"RobotServer-{op}", daemon=True
        )
        self._thread.start()
        return self.op_id

    def _run(self, op_id: int, op: str, call: Callable[[], dict[str, Any] | None]) -> None:
        try:
            result = call()
            try:  # the metadata travels in status replies: short scalars only
                report = (op_id, op, msgspec.convert(dict(result or {}), Metrics), None)
            except (msgspec.ValidationError, TypeError, ValueError) as exc:
                report = (op_id, op, {}, f"driver.{op} returned invalid metadata: {exc}")
        except Exception as exc:
            logger.error("driver.%s failed: %r", op, exc)
            report = (op_id, op, {}, f"driver.{op} failed: {exc!r}")
        self._report = report

    def collect(self) -> tuple[str, str | None] | None:
        """(op, error) of the operation if its worker has finished (now collected), else None."""
        if self._thread is None or self._thread.is_alive():
            return None
        self._thread.join()
        self._thread = None
        op_id, op, self.result, self.error = self._report
        self.done = op_id
        return op, self.error

    def join(self, timeout_s: float) -> None:
        """Wait up to ``timeout_s`` [s] for a running worker."""
        if self._thread is not None:
            self._thread.join(timeout_s)
