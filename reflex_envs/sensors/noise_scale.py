"""One factor on a sensor model's noise: ``scale_noise(noise, 2.0)`` is twice as noisy."""

from __future__ import annotations

import math
from dataclasses import replace

from reflex_envs.sensors.detection import ContactProbability, Dropout, FalsePositive, MinForce
from reflex_envs.sensors.measurement_noise import ForceNoise, LocationNoise
from reflex_envs.sensors.noise import TactileNoise
from reflex_envs.sensors.stage import StageSpec
from reflex_envs.sensors.timing import Latency, SampleHold


def check_noise_scale(scale: object) -> float:
    """``scale`` as a float, or a ValueError/TypeError naming ``tactile_noise_scale``."""
    if isinstance(scale, bool) or not isinstance(scale, int | float):
        raise TypeError(f"tactile_noise_scale must be a number >= 0, got {scale!r}")
    if not (math.isfinite(scale) and scale >= 0.0):
        raise ValueError(f"tactile_noise_scale must be a finite number >= 0, got {scale!r}")
    return float(scale)


def _scaled(stage: StageSpec, s: float) -> StageSpec | None:
    """``stage`` with its magnitudes times ``s``; None where ``s == 0`` removes it."""
    if isinstance(stage, SampleHold | Latency):
        return stage  # the sensor's rate and delay are hardware timing, not noise
    if s == 0.0:
        return None
    if isinstance(stage, MinForce):
        return replace(stage, newtons=stage.newtons * s)
    if isinstance(stage, FalsePositive):
        return replace(stage, rate=min(1.0, stage.rate * s))
    if isinstance(stage, LocationNoise):
        return replace(stage, std_rad=stage.std_rad * s)
    if isinstance(stage, ForceNoise):
        return replace(stage, std_newton=stage.std_newton * s)
    if isinstance(stage, ContactProbability):
        return replace(
            stage,
            force_50_newton=stage.force_50_newton * s,
            width_newton=stage.width_newton * s,
            logit_std=stage.logit_std * s,
        )
    if isinstance(stage, Dropout):
        return replace(stage, p=min(1.0, stage.p * s))
    raise ValueError(
        f"tactile_noise_scale cannot scale the stage {stage!r}: only the built-in stages "
        "(MinForce, FalsePositive, LocationNoise, ForceNoise, ContactProbability, Dropout, "
        "SampleHold, Latency) have known magnitudes; use tactile_noise_scale=1"
    )


def scale_noise(noise: TactileNoise, scale: float) -> TactileNoise:
    """``noise`` with every magnitude times ``scale`` (1: unchanged, 0: the ideal sensor).

    Scaled: the detection threshold (:class:`MinForce`), the false-positive and dropout rates
    (clipped to 1), the location and force noise standard deviations, and the contact
    classifier's 50 % force, width and logit noise. Not scaled: the sample rate and latency
    (:class:`SampleHold`, :class:`Latency`) and a ghost contact's force. At 0 every noise stage
    is removed, leaving the timing stages: an ideal sensor at the preset's rate and delay.
    """
    s = check_noise_scale(scale)
    if s == 1.0:
        return noise
    stages = (_scaled(stage, s) for stage in noise.stages)
    return TactileNoise(tuple(stage for stage in stages if stage is not None))
