"""Procedural collision meshes (vertex clouds) for the superquadric and torus objects.

MuJoCo collides a mesh through its convex hull, so only vertices are generated: a superquadric
with exponents in (0, 2) is convex and is one mesh; a torus is a ring of convex pieces, each the
hull of one tube segment, so that its hole stays open. All vertices are in metres, in the object
frame (centre at the origin, z the axis of symmetry).
"""

from __future__ import annotations

import numpy as np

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


def _signed_power(v: np.ndarray, e: float) -> np.ndarray:
    return np.sign(v) * np.abs(v) ** e


def superquadric_vertices(
    axes: tuple[float, float, float],
    e1: float,
    e2: float,
    latitudes: int = SUPERQUADRIC_LATITUDES,
    longitudes: int = SUPERQUADRIC_LONGITUDES,
) -> np.ndarray:
    """Surface points of the superquadric with semi-axes ``axes`` [m], exponents e1 (z), e2 (xy).

    The parametrisation of :class:`reflex_envs.geometry.Superquadric`: x = a cos^e1(eta)
    cos^e2(omega), y = b cos^e1(eta) sin^e2(omega), z = c sin^e1(eta), on ``latitudes`` evenly
    spaced rings plus one :data:`SUPERQUADRIC_POLE_RING` from each pole. Each pole is one vertex;
    shape ``(latitudes * longitudes + 2, 3)``.
    """
    a, b, c = axes
    near_pole = np.pi / 2 - SUPERQUADRIC_POLE_RING
    eta = np.concatenate(
        [[-near_pole], np.linspace(-np.pi / 2, np.pi / 2, latitudes)[1:-1], [near_pole]]
    )
    omega = np.arange(longitudes) * (2.0 * np.pi / longitudes)
    ee, ww = np.meshgrid(eta, omega, indexing="ij")
    ring = _signed_power(np.cos(ee), e1)
    sides = np.stack(
        [
            a * ring * _signed_power(np.cos(ww), e2),
            b * ring * _signed_power(np.sin(ww), e2),
            c * _signed_power(np.sin(ee), e1),
        ],
        axis=-1,
    ).reshape(-1, 3)
    poles = np.array([[0.0, 0.0, -c], [0.0, 0.0, c]])
    return np.concatenate([poles[:1], sides, poles[1:]])


def torus_piece_vertices(
    major_radius: float,
    minor_radius: float,
    segments: int = TORUS_SEGMENTS,
    tube_vertices: int = TORUS_TUBE_VERTICES,
    rings_per_segment: int = TORUS_RINGS_PER_SEGMENT,
) -> list[np.ndarray]:
    """Vertices of each convex piece of the torus about z with radii R, r [m], object frame.

    Piece k spans the ring angles [2 pi k / segments, 2 pi (k + 1) / segments]; neighbours share
    their end cross-sections, so the pieces close the ring without gaps. The hole keeps an inner
    radius of (R - r) cos(pi / segments). Each array has shape ``(rings_per_segment *
    tube_vertices, 3)``.
    """
    v = np.arange(tube_vertices) * (2.0 * np.pi / tube_vertices)
    radial = major_radius + minor_radius * np.cos(v)
    height = minor_radius * np.sin(v)
    pieces = []
    for k in range(segments):
        u = (k + np.linspace(0.0, 1.0, rings_per_segment)) * (2.0 * np.pi / segments)
        uu, rr = np.meshgrid(u, radial, indexing="ij")
        zz = np.broadcast_to(height, uu.shape)
        pieces.append(np.stack([rr * np.cos(uu), rr * np.sin(uu), zz], axis=-1).reshape(-1, 3))
    return pieces
