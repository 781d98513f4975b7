"""Procedural collision meshes (vertex clouds) for the superquadric and torus objects.

MuJoCo collides a mesh through its convex hull, so only vertices are generated: a superquadric
with exponents in (0, 2) is convex and is one mesh; a torus is a ring of convex pieces, each the
hull of one tube segment, so that its hole stays open. All vertices are in metres, in the object
frame (centre at the origin, z the axis of symmetry).
"""

from __future__ import annotations

import numpy as np

from reflex_envs.geometry import Superquadric, Torus

SUPERQUADRIC_LATITUDES = 13
"""Latitude rings of a superquadric mesh, poles included (odd, so the equator is one)."""
SUPERQUADRIC_LONGITUDES = 24
"""Vertices per latitude ring (a multiple of 4, so the x and y extremes are vertices)."""
SUPERQUADRIC_POLE_RING = 0.03
"""Latitude [rad] from each pole of one extra ring: it makes the facets around the poles nearly
flat, so that the mesh rests upright on its pole instead of on a tilted facet."""
TORUS_SEGMENTS = 12
"""Convex pieces around a torus ring."""
TORUS_TUBE_VERTICES = 12
"""Vertices per tube cross-section (a multiple of 4: innermost, outermost, top, bottom points)."""
TORUS_RINGS_PER_SEGMENT = 3
"""Tube cross-sections per piece: both ends and the middle (which fills the outer bulge)."""


def superquadric_vertices(
    shape: Superquadric,
    latitudes: int = SUPERQUADRIC_LATITUDES,
    longitudes: int = SUPERQUADRIC_LONGITUDES,
) -> np.ndarray:
    """Surface points of ``shape`` [m] (:meth:`Superquadric.point`) on ``latitudes`` evenly
    spaced rings plus one :data:`SUPERQUADRIC_POLE_RING` from each pole, ``longitudes`` points
    each. Each pole is one vertex; shape ``(latitudes * longitudes + 2, 3)``."""
    c = shape.axes[2]
    near_pole = np.pi / 2 - SUPERQUADRIC_POLE_RING
    eta = np.concatenate(
        [[-near_pole], np.linspace(-np.pi / 2, np.pi / 2, latitudes)[1:-1], [near_pole]]
    )
    omega = np.arange(longitudes) * (2.0 * np.pi / longitudes)
    sides = shape.point(*np.meshgrid(eta, omega, indexing="ij")).reshape(-1, 3)
    poles = np.array([[0.0, 0.0, -c], [0.0, 0.0, c]])
    return np.concatenate([poles[:1], sides, poles[1:]])


def torus_piece_vertices(
    shape: Torus,
    segments: int = TORUS_SEGMENTS,
    tube_vertices: int = TORUS_TUBE_VERTICES,
    rings_per_segment: int = TORUS_RINGS_PER_SEGMENT,
) -> list[np.ndarray]:
    """Vertices [m] of each convex piece of the torus ``shape`` (:meth:`Torus.point`).

    Piece k spans the ring angles [2 pi k / segments, 2 pi (k + 1) / segments]; neighbours share
    their end cross-sections, so the pieces close the ring without gaps. The hole keeps an inner
    radius of (R - r) cos(pi / segments). Each array has shape ``(rings_per_segment *
    tube_vertices, 3)``.
    """
    v = np.arange(tube_vertices) * (2.0 * np.pi / tube_vertices)
    pieces = []
    for k in range(segments):
        u = (k + np.linspace(0.0, 1.0, rings_per_segment)) * (2.0 * np.pi / segments)
        pieces.append(shape.point(*np.meshgrid(u, v, indexing="ij")).reshape(-1, 3))
    return pieces
