"""The server's state-to-command latency record: publication times by state and the samples."""

from __future__ import annotations

from collections import deque

import numpy as np

LATENCY_SAMPLES = 1 << 16
"""Latency samples kept (5.5 min at 200 Hz); older ones are dropped."""
PUBLISH_RING = 64
"""Publication times kept, by state seq (more than the oldest state a command may answer)."""


class LatencyRecorder:
    """From a state's publication to the arrival of a command answering it [ns]."""

    def __init__(self) -> None:
        self._published_ns = [0] * PUBLISH_RING
        self._samples_ns: deque[int] = deque(maxlen=LATENCY_SAMPLES)

    def published(self, seq: int, now_ns: int) -> None:
        """State ``seq`` went out at ``now_ns`` (``time.monotonic_ns()``)."""
        self._published_ns[seq % PUBLISH_RING] = now_ns

    def answered(self, state_seq: int, now_ns: int) -> None:
        """A command answering state ``state_seq`` (at most PUBLISH_RING old) arrived."""
        self._samples_ns.append(now_ns - self._published_ns[state_seq % PUBLISH_RING])

    def clear(self) -> None:
        self._samples_ns.clear()

    def summary_ms(self) -> dict[str, float]:
        """Over the kept samples [ms]: ``count``, and when there are any ``p50``, ``p99``,
        ``max``, ``mean``."""
        if not self._samples_ns:
            return {"count": 0}
        a = np.array(self._samples_ns) / 1e6
        p50, p99 = np.percentile(a, [50, 99])
        return {
            "count": len(a),
            "p50": float(p50),
            "p99": float(p99),
            "max": float(a.max()),
            "mean": float(a.mean()),
        }
