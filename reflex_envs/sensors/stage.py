"""The two contracts of the noise pipeline: a picklable stage spec and the runtime stage it builds.

Specs are frozen dataclasses of numbers (SI units, Hz, seconds) with a ``build`` method; runtime
stages keep the state (held samples, delay buffers) and the random generator of one episode.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from reflex_envs.sensors.reading import TactileReading


class Stage(Protocol):
    """One runtime step of the sensor model; never mutates its input reading."""

    def reset(self, rng: np.random.Generator) -> None:
        """Start an episode: clear the state, draw every random number from ``rng``."""

    def __call__(self, reading: TactileReading, t: float) -> TactileReading:
        """Process the reading of the control step at time ``t`` [s] (non-decreasing)."""


@runtime_checkable
class StageSpec(Protocol):
    """A picklable description of a stage."""

    def build(self, radius: float) -> Stage:
        """A fresh runtime stage for fingertip spheres of ``radius`` [m]."""
