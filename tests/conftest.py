"""Shared fixtures: one instance of every surface family with fixed parameters."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")  # headless rendering; must precede importing mujoco

import numpy as np  # noqa: E402
import pytest  # noqa: E402

from reflex_envs.geometry import Ellipsoid, Superquadric, Surface, Torus

SURFACES: dict[str, Surface] = {
    "ellipsoid": Ellipsoid((0.045, 0.031, 0.022)),
    "sphere": Ellipsoid((0.03, 0.03, 0.03)),
    "superquadric_boxy": Superquadric((0.03, 0.04, 0.05), 0.4, 0.5),
    "superquadric_round": Superquadric((0.02, 0.05, 0.055), 1.0, 1.1),
    "superquadric_pinched": Superquadric((0.04, 0.03, 0.05), 1.4, 1.3),
    "torus": Torus(0.045, 0.02),
}


@pytest.fixture(params=list(SURFACES), ids=list(SURFACES))
def surface(request: pytest.FixtureRequest) -> Surface:
    return SURFACES[request.param]


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)
