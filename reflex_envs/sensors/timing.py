"""Timing stages: the sensor's sample rate (sample-and-hold) and its latency."""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from reflex_envs.checks import check_int, check_number
from reflex_envs.sensors.reading import TactileReading
from reflex_envs.sensors.stage import Stage

SENSOR_RATE_HZ = 200.0
"""Sample rate of the paper's fingertip sensor [Hz]."""
MIN_RATE_HZ = 1.0
"""Slowest sensor rate a stage accepts [Hz]."""
MAX_RATE_HZ = 1000.0
"""Fastest sensor rate a stage accepts [Hz]: the simulation's physics rate (1 ms timestep), the
finest time step a reading can change on."""
MAX_LATENCY_S = 1.0
"""Longest latency a :class:`Latency` accepts [s]."""

_TICK_TOLERANCE = 1e-6
"""Slack [sample periods] so that a time a rounding error short of a sample tick counts as it."""


def _check_rate(name: str, rate_hz: float) -> None:
    check_number(name, rate_hz, low=MIN_RATE_HZ, high=MAX_RATE_HZ)


def sample_index(t: float, rate_hz: float) -> int:
    """Index of the sensor sample period that contains time ``t`` [s] at ``rate_hz`` [Hz]."""
    return math.floor(t * rate_hz + _TICK_TOLERANCE)


class _SampleClock:
    """Sample indices of successive calls; rejects time running backward."""

    def __init__(self, rate_hz: float) -> None:
        self._rate_hz = rate_hz
        self.last: int | None = None

    def tick(self, t: float) -> tuple[int, bool]:
        """(sample index of ``t``, whether it starts a new sample)."""
        index = sample_index(t, self._rate_hz)
        if self.last is not None and index < self.last:
            raise ValueError(f"time went backward to t={t!r} s; reset the sensor first")
        is_new = index != self.last
        self.last = index
        return index, is_new


@dataclass(frozen=True)
class SampleHold:
    """The sensor samples at ``rate_hz`` [Hz]; between samples the last one is held.

    A new sample is taken at the first call in each sample period [k/rate, (k+1)/rate), so
    100 Hz called every 5 ms changes its output every other call. A rate above the call rate
    passes every reading through. ``rate_hz`` lies in [:data:`MIN_RATE_HZ`,
    :data:`MAX_RATE_HZ`] = [1, 1000] Hz.
    """

    rate_hz: float = SENSOR_RATE_HZ

    def __post_init__(self) -> None:
        _check_rate("SampleHold.rate_hz", self.rate_hz)

    def build(self, radius: float) -> Stage:
        return _SampleHoldStage(self.rate_hz)


class _SampleHoldStage:
    def __init__(self, rate_hz: float) -> None:
        self._clock = _SampleClock(rate_hz)
        self._held = TactileReading.no_contact()

    def reset(self, rng: np.random.Generator) -> None:
        self._clock.last = None

    def __call__(self, reading: TactileReading, t: float) -> TactileReading:
        if self._clock.tick(t)[1]:
            self._held = reading.copy()
        return self._held


@dataclass(frozen=True)
class Latency:
    """The output lags by ``samples`` whole sensor samples at ``rate_hz`` [Hz].

    Delay [s] = samples / rate_hz. Put it after a :class:`SampleHold` of the same rate (which
    :class:`~reflex_envs.sensors.noise.TactileNoise` checks): it buffers the first reading of
    each sample period and returns the one ``samples`` periods older, or "no contact" until
    that much history exists. ``rate_hz`` lies in [1, 1000] Hz and the delay is at most
    :data:`MAX_LATENCY_S` (1 s).
    """

    samples: int
    rate_hz: float = SENSOR_RATE_HZ

    def __post_init__(self) -> None:
        _check_rate("Latency.rate_hz", self.rate_hz)
        most = math.floor(MAX_LATENCY_S * self.rate_hz)
        check_int("Latency.samples", self.samples, low=0, high=most)

    @property
    def seconds(self) -> float:
        """The delay [s]."""
        return self.samples / self.rate_hz

    def build(self, radius: float) -> Stage:
        return _LatencyStage(self.samples, self.rate_hz)


class _LatencyStage:
    def __init__(self, samples: int, rate_hz: float) -> None:
        self._samples = samples
        self._clock = _SampleClock(rate_hz)
        self._buffer: deque[tuple[int, TactileReading]] = deque()

    def reset(self, rng: np.random.Generator) -> None:
        self._clock.last = None
        self._buffer.clear()

    def __call__(self, reading: TactileReading, t: float) -> TactileReading:
        index, is_new = self._clock.tick(t)
        if is_new:
            self._buffer.append((index, reading.copy()))
        target = index - self._samples
        # Keep the newest sample at or before the target period and everything after it.
        while len(self._buffer) > 1 and self._buffer[1][0] <= target:
            self._buffer.popleft()
        oldest_index, oldest = self._buffer[0]
        return oldest if oldest_index <= target else TactileReading.no_contact(len(reading.prob))
