"""Analytic geometry (numpy only): the object shape families, contact surfaces and the antipodal
grasp-stability function."""

from reflex_envs.geometry.contact_spread import (
    min_pair_distance,
    pair_distances,
    separation_barrier,
    separation_barrier_gradient,
    spread_energy,
    spread_gradient,
)
from reflex_envs.geometry.ellipsoid import Ellipsoid
from reflex_envs.geometry.families import SOLIDS, SURFACE_FAMILIES, random_surface
from reflex_envs.geometry.grasp_stability import (
    contact_arrays,
    cross_finger_gradient,
    cross_finger_gradient_rows,
    grasp_angle_gradients,
    grasp_angle_rows,
    grasp_angles,
    grasp_stability,
    stability_gradient,
    stability_gradient_rows,
)
from reflex_envs.geometry.primitives import Box, Cylinder
from reflex_envs.geometry.solid import Solid
from reflex_envs.geometry.superquadric import Superquadric
from reflex_envs.geometry.surface import Surface
from reflex_envs.geometry.torus import Torus

__all__ = [
    "SOLIDS",
    "SURFACE_FAMILIES",
    "Box",
    "Cylinder",
    "Ellipsoid",
    "Solid",
    "Superquadric",
    "Surface",
    "Torus",
    "contact_arrays",
    "cross_finger_gradient",
    "cross_finger_gradient_rows",
    "grasp_angle_gradients",
    "grasp_angle_rows",
    "grasp_angles",
    "grasp_stability",
    "min_pair_distance",
    "pair_distances",
    "random_surface",
    "separation_barrier",
    "separation_barrier_gradient",
    "spread_energy",
    "spread_gradient",
    "stability_gradient",
    "stability_gradient_rows",
]
