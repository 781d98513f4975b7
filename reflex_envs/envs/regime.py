"""The physical regime of a Grasp episode: fingertip friction and object mass, fixed or drawn.

A value is a number or a ``(low, high)`` uniform range. Numbers consume no randomness, so the
default regime (friction 1.0, mass scale 1.0) draws exactly what it always drew; ranges are drawn
from ``env.np_random`` at reset, after the object and pose (friction first, then mass scale).
"""

from __future__ import annotations

import copy
import math
from collections.abc import Hashable
from dataclasses import dataclass

import mujoco
import numpy as np

Value = float | tuple[float, float]
"""A number or a (low, high) uniform range."""


def check_value(name: str, value: object, low: float, high: float) -> Value:
    """``value`` as a float or a (low, high) tuple inside [low, high], or a clear error."""
    allowed = f"a number in [{low}, {high}] or a (low, high) range inside it"
    if isinstance(value, bool) or not isinstance(value, int | float | tuple | list):
        raise TypeError(f"{name} must be {allowed}, got {value!r}")
    if isinstance(value, tuple | list):
        if len(value) != 2 or any(
            isinstance(v, bool) or not isinstance(v, int | float) for v in value
        ):
            raise ValueError(f"{name} range must be two numbers (low, high), got {value!r}")
        a, b = float(value[0]), float(value[1])
        if not (math.isfinite(a) and math.isfinite(b) and low <= a <= b <= high):
            raise ValueError(f"{name} range must satisfy {low} <= low <= high <= {high}, "
                             f"got {value!r}")  # fmt: skip
        return (a, b)
    v = float(value)
    if not (math.isfinite(v) and low <= v <= high):
        raise ValueError(f"{name} must be {allowed}, got {value!r}")
    return v


def draw(value: Value, rng: np.random.Generator) -> float:
    """A number as it is; a range drawn uniformly from ``rng``."""
    if isinstance(value, tuple):
        return float(rng.uniform(value[0], value[1]))
    return value


@dataclass(frozen=True)
class PhysicalRegime:
    """Fingertip sliding friction and object mass factor, numbers or (low, high) ranges.

    ``friction``: the sliding coefficient of the fingertip geoms. They have contact priority over
    every object, so it is the coefficient of each fingertip-object contact (and of fingertip-
    table contacts). ``mass_scale``: factor on the object's mass and rotational inertia.
    """

    friction: Value = 1.0
    mass_scale: Value = 1.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "friction", check_value("friction", self.friction, 0.01, 10.0))
        object.__setattr__(
            self, "mass_scale", check_value("mass_scale", self.mass_scale, 0.01, 100.0)
        )

    def sample(self, rng: np.random.Generator) -> tuple[float, float]:
        """(friction, mass scale) of one episode; draws only for ranges."""
        return draw(self.friction, rng), draw(self.mass_scale, rng)


def regime_model(
    pristine: mujoco.MjModel,
    copies: dict[Hashable, mujoco.MjModel],
    key: Hashable,
    fingertip_geoms: np.ndarray,
    object_body: int,
    friction: float,
    mass_scale: float,
) -> mujoco.MjModel:
    """The model of an episode with this friction and mass scale.

    ``pristine`` itself (shared, never modified) when both equal its own values; otherwise the
    env's private copy of it (kept in ``copies`` under ``key``, the object spec) set to them.
    """
    if mass_scale == 1.0 and np.all(pristine.geom_friction[fingertip_geoms, 0] == friction):
        return pristine
    model = copies.get(key)
    if model is None:
        model = copies[key] = copy.copy(pristine)
    model.geom_friction[fingertip_geoms, 0] = friction
    model.body_mass[object_body] = pristine.body_mass[object_body] * mass_scale
    model.body_inertia[object_body] = pristine.body_inertia[object_body] * mass_scale
    mujoco.mj_setConst(model, mujoco.MjData(model))  # subtree masses, inverse weights
    return model
