"""Command-line forms of the Grasp regime kwargs: ``0.4``, ``0.3:0.6``, ``friction=0.3,0.5``."""

from __future__ import annotations

import argparse
from typing import Any

SWEEP_AXES = ("friction", "mass_scale", "tactile_noise_scale", "disturbance", "pregrasp_error")
"""The env kwargs ``--sweep`` can vary."""
RANGE_AXES = ("friction", "mass_scale")
"""Those that also take a LOW:HIGH range, drawn per episode."""


def parse_regime_value(text: str) -> float | tuple[float, float]:
    """``"0.4"`` -> 0.4; ``"0.3:0.6"`` -> (0.3, 0.6) (argparse type; the env checks bounds)."""
    try:
        if ":" in text:
            low, high = text.split(":")
            return (float(low), float(high))
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected a number or LOW:HIGH, got {text!r}"
        ) from None


def parse_sweep(text: str) -> tuple[str, tuple[Any, ...]]:
    """``"friction=0.3,0.5"`` -> ("friction", (0.3, 0.5)) (argparse type).

    AXIS is one of :data:`SWEEP_AXES` (dashes allowed: ``mass-scale``); values are numbers,
    LOW:HIGH ranges for :data:`RANGE_AXES`, or disturbance names.
    """
    axis, sep, values = text.partition("=")
    axis = axis.strip().replace("-", "_")
    if not sep or axis not in SWEEP_AXES:
        raise argparse.ArgumentTypeError(
            f"expected AXIS=V1,V2,... with AXIS one of {', '.join(SWEEP_AXES)}, got {text!r}"
        )
    items = [v.strip() for v in values.split(",") if v.strip()]
    if not items:
        raise argparse.ArgumentTypeError(f"the sweep over {axis} has no values: {text!r}")
    if axis == "disturbance":
        return axis, tuple(items)
    parsed = tuple(parse_regime_value(v) for v in items)
    if axis not in RANGE_AXES and any(isinstance(v, tuple) for v in parsed):
        raise argparse.ArgumentTypeError(f"{axis} takes numbers only, got {text!r}")
    return axis, parsed
