"""The registry of surface families that environments draw from by name."""

from __future__ import annotations

import numpy as np

from reflex_envs.geometry.ellipsoid import Ellipsoid
from reflex_envs.geometry.superquadric import Superquadric
from reflex_envs.geometry.surface import Surface
from reflex_envs.geometry.torus import Torus

SURFACE_FAMILIES: dict[str, type[Ellipsoid] | type[Superquadric] | type[Torus]] = {
    "ellipsoid": Ellipsoid,
    "superquadric": Superquadric,
    "torus": Torus,
}
"""Family name -> class with ``random(rng)`` and ``max_extent()``, in the paper's Table I order."""


def random_surface(family: str, rng: np.random.Generator) -> Surface:
    """A surface of ``family``, parameters drawn from ``rng`` in the family's documented ranges."""
    try:
        cls = SURFACE_FAMILIES[family]
    except KeyError:
        raise ValueError(
            f"unknown surface family {family!r}; valid: {', '.join(SURFACE_FAMILIES)}"
        ) from None
    return cls.random(rng)
