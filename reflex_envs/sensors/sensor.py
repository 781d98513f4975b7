"""The runtime tactile sensor: a noise model built into stages and run once per control step."""

from __future__ import annotations

import numpy as np

from reflex_envs.checks import check_positive
from reflex_envs.sensors.noise import TactileNoise, make_tactile_noise
from reflex_envs.sensors.reading import TactileReading


class TactileSensor:
    """Turns ideal readings into what the modelled sensor reports.

    Call :meth:`reset` with the episode's generator (derived from ``env.np_random``) before the
    first reading; every random number is drawn from it, and each call draws the same amount
    whatever the contact state, so equal seeds and equal inputs give equal outputs.
    """

    def __init__(self, noise: str | TactileNoise, radius: float) -> None:
        """``noise``: a preset name or a model; ``radius``: fingertip sphere radius [m]."""
        check_positive("TactileSensor.radius", radius)
        self.noise = make_tactile_noise(noise)
        self.radius = radius
        self._stages = [spec.build(radius) for spec in self.noise.stages]
        self._is_reset = False

    def reset(self, rng: np.random.Generator) -> None:
        """Start an episode: clear held samples and delay buffers; draw from ``rng`` from now."""
        for stage in self._stages:
            stage.reset(rng)
        self._is_reset = True

    def __call__(self, ideal: TactileReading, t: float) -> TactileReading:
        """The reading reported at control-step time ``t`` [s] (non-decreasing within an
        episode) for the ideal reading ``ideal``, which is left unchanged."""
        if not self._is_reset:
            raise RuntimeError("call TactileSensor.reset(rng) before reading the sensor")
        reading = ideal
        for stage in self._stages:
            reading = stage(reading, t)
        return reading.copy()
