"""Analytic contact geometry: surfaces and the antipodal grasp-stability function (numpy only)."""

from reflex_envs.geometry.ellipsoid import Ellipsoid
from reflex_envs.geometry.families import SURFACE_FAMILIES, random_surface
from reflex_envs.geometry.grasp_stability import (
    cross_finger_gradient,
    grasp_angle_gradients,
    grasp_angles,
    grasp_stability,
    stability_gradient,
)
from reflex_envs.geometry.superquadric import Superquadric
from reflex_envs.geometry.surface import Surface
from reflex_envs.geometry.torus import Torus

__all__ = [
    "SURFACE_FAMILIES",
    "Ellipsoid",
    "Superquadric",
    "Surface",
    "Torus",
    "cross_finger_gradient",
    "grasp_angle_gradients",
    "grasp_angles",
    "grasp_stability",
    "random_surface",
    "stability_gradient",
]
