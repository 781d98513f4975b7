"""Sensor noise models as data: :class:`TactileNoise` (a tuple of stage specs) and presets.

Recommended stage order, which the presets follow:

1. ideal reading (:func:`~reflex_envs.sensors.ideal.ideal_reading`),
2. :class:`MinForce` - detection needs a minimum true normal force,
3. :class:`FalsePositive` - ghost contacts enter where nothing was detected,
4. :class:`LocationNoise`, 5. :class:`ForceNoise` - measurement errors (ghosts included),
6. :class:`ContactProbability` - the classifier scores the measured force,
7. :class:`Dropout` - whole samples lost on the way out,
8. :class:`SampleHold` - the sensor's rate: one sample per period, held between,
9. :class:`Latency` - the samples arrive whole periods late.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from reflex_envs.sensors.detection import ContactProbability, Dropout, FalsePositive, MinForce
from reflex_envs.sensors.measurement_noise import ForceNoise, LocationNoise
from reflex_envs.sensors.stage import StageSpec
from reflex_envs.sensors.timing import SENSOR_RATE_HZ, Latency, SampleHold


@dataclass(frozen=True)
class TactileNoise:
    """A tactile sensor model: the stage specs applied in order to the ideal reading."""

    stages: tuple[StageSpec, ...] = ()

    def __post_init__(self) -> None:
        if isinstance(self.stages, str) or not isinstance(self.stages, Sequence):
            raise TypeError(
                f"TactileNoise.stages must be a tuple of stage specs, got {self.stages!r}"
            )
        object.__setattr__(self, "stages", tuple(self.stages))
        for stage in self.stages:
            if not isinstance(stage, StageSpec):
                raise TypeError(f"not a stage spec (it has no build method): {stage!r}")
        rates = {s.rate_hz for s in self.stages if isinstance(s, SampleHold | Latency)}
        if len(rates) > 1:
            raise ValueError(f"SampleHold and Latency must share one rate_hz, got {sorted(rates)}")


PRESETS: dict[str, TactileNoise] = {
    "none": TactileNoise((SampleHold(SENSOR_RATE_HZ),)),
    "paper": TactileNoise(
        (
            MinForce(0.5),
            FalsePositive(rate=0.0005, force_newton=1.0),
            LocationNoise(math.radians(2.5)),
            ForceNoise(0.1),
            ContactProbability(force_50_newton=0.6, width_newton=0.1, logit_std=0.3),
            Dropout(0.002),
            SampleHold(SENSOR_RATE_HZ),
            Latency(1, SENSOR_RATE_HZ),
        )
    ),
    "harsh": TactileNoise(
        (
            MinForce(1.5),
            FalsePositive(rate=0.01, force_newton=2.0),
            LocationNoise(math.radians(7.0)),
            ForceNoise(0.3),
            ContactProbability(force_50_newton=1.7, width_newton=0.25, logit_std=0.6),
            Dropout(0.02),
            SampleHold(100.0),
            Latency(2, 100.0),
        )
    ),
}
"""Named sensor models: "none" (ideal at 200 Hz), "paper" (the paper's sensor, realistic),
"harsh" (a worse sensor for robustness tests)."""


def make_tactile_noise(spec: str | TactileNoise) -> TactileNoise:
    """The noise model named by a preset, or ``spec`` itself if it is a :class:`TactileNoise`."""
    if isinstance(spec, TactileNoise):
        return spec
    if isinstance(spec, str):
        if spec not in PRESETS:
            raise ValueError(
                f"unknown tactile noise preset {spec!r}; valid presets: {', '.join(PRESETS)}"
            )
        return PRESETS[spec]
    raise TypeError(f"tactile noise must be a preset name or a TactileNoise, got {spec!r}")
