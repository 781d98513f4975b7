"""The registries of shape families: every object solid, and the analytic contact surfaces."""

from __future__ import annotations

import numpy as np

from reflex_envs.geometry.ellipsoid import Ellipsoid
from reflex_envs.geometry.primitives import Box, Cylinder
from reflex_envs.geometry.solid import Solid
from reflex_envs.geometry.superquadric import Superquadric
from reflex_envs.geometry.surface import Surface
from reflex_envs.geometry.torus import Torus

SOLIDS: dict[str, type[Solid]] = {
    "box": Box,
    "cylinder": Cylinder,
    "ellipsoid": Ellipsoid,
    "superquadric": Superquadric,
    "torus": Torus,
}
"""Family name -> the family's one shape model (support, volume; built by ``from_size``), used
by the geometry and the simulator's objects alike."""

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
