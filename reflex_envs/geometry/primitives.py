"""Box and cylinder: solids with a support function and a volume (no contact surface model)."""

from __future__ import annotations

import math
from typing import ClassVar

import numpy as np

from reflex_envs.geometry.solid import Array, Solid


class Box(Solid):
    """Box with half extents (hx, hy, hz) [m] along the frame's x, y, z."""

    family: ClassVar[str] = "box"
    SIZE_NAMES: ClassVar[tuple[str, ...]] = ("hx", "hy", "hz")

    def __init__(self, half_extents: tuple[float, float, float]) -> None:
        self.half_extents = tuple(float(h) for h in half_extents)

    @classmethod
    def from_size(cls, size: tuple[float, ...], exponents: tuple[float, float] | None) -> Box:
        return cls(size)

    @property
    def size(self) -> tuple[float, ...]:
        return self.half_extents

    def support(self, directions: Array) -> Array:
        return np.abs(directions) @ np.asarray(self.half_extents)

    @property
    def volume(self) -> float:
        hx, hy, hz = self.half_extents
        return 8.0 * hx * hy * hz

    def width_culprit(self, widest: bool) -> str:
        if widest:
            return f"hx = {self.half_extents[0]} m and hy = {self.half_extents[1]} m (the diagonal)"
        return super().width_culprit(widest)


class Cylinder(Solid):
    """Cylinder about the frame's z axis with ``radius`` and ``half_height`` [m]."""

    family: ClassVar[str] = "cylinder"
    SIZE_NAMES: ClassVar[tuple[str, ...]] = ("radius", "half_height")

    def __init__(self, radius: float, half_height: float) -> None:
        self.radius = float(radius)
        self.half_height = float(half_height)

    @classmethod
    def from_size(cls, size: tuple[float, ...], exponents: tuple[float, float] | None) -> Cylinder:
        return cls(*size)

    @property
    def size(self) -> tuple[float, ...]:
        return (self.radius, self.half_height)

    def support(self, directions: Array) -> Array:
        horizontal = np.hypot(directions[:, 0], directions[:, 1])
        return self.radius * horizontal + self.half_height * np.abs(directions[:, 2])

    @property
    def volume(self) -> float:
        return 2.0 * math.pi * self.radius**2 * self.half_height

    def width_culprit(self, widest: bool) -> str:
        return f"radius = {self.radius} m"
