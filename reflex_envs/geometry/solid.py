"""The contract of every object shape: a centrally symmetric solid in its own frame.

One model per shape family serves the geometry (support function, volume) and the simulator,
which builds the family's MuJoCo geoms from the same object (:mod:`reflex_envs.sim.objects`).
Lengths in metres; the frame is centred at the solid's centre, z up when it rests upright.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import ClassVar

import numpy as np

Array = np.ndarray


class Solid(ABC):
    """A centrally symmetric solid: it spans [-support(d), support(d)] along a direction d."""

    family: ClassVar[str]
    SIZE_NAMES: ClassVar[tuple[str, ...]]
    """Meaning of :attr:`size`, lengths [m] along the solid's frame."""

    @classmethod
    @abstractmethod
    def from_size(cls, size: tuple[float, ...], exponents: tuple[float, float] | None) -> Solid:
        """The solid of ``size`` (:attr:`SIZE_NAMES`) [m] and shape ``exponents`` (or None)."""

    @property
    @abstractmethod
    def size(self) -> tuple[float, ...]:
        """The lengths of :attr:`SIZE_NAMES` [m]."""

    @abstractmethod
    def support(self, directions: Array) -> Array:
        """Farthest extent [m] from the centre along unit ``directions`` (N, 3); shape (N,)."""

    @property
    @abstractmethod
    def volume(self) -> float:
        """Volume [m^3]."""

    def width_culprit(self, widest: bool) -> str:
        """The size parameter that sets the widest (or narrowest) horizontal width, for error
        messages: the larger (smaller) of the first two."""
        (x, y), s = self.SIZE_NAMES[:2], self.size
        key, value = (max if widest else min)(((x, s[0]), (y, s[1])), key=lambda kv: kv[1])
        return f"{key} = {value} m"
