"""Analytic surfaces: implicit function, projection, normals, sampling."""

from __future__ import annotations

import numpy as np
import pytest

from reflex_envs.geometry import (
    SURFACE_FAMILIES,
    Ellipsoid,
    Superquadric,
    Surface,
    Torus,
    random_surface,
)


def _near_surface(surface: Surface, rng: np.random.Generator, n: int, spread: float) -> np.ndarray:
    """Points offset from the surface along random directions by up to ``spread`` [m]."""
    base = surface.sample(rng, n)
    return base + spread * rng.uniform(-1, 1, size=(n, 1)) * _unit(rng.normal(size=(n, 3)))


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def test_samples_lie_on_surface(surface: Surface, rng: np.random.Generator) -> None:
    points = surface.sample(rng, 500)
    assert points.shape == (500, 3)
    assert np.max(np.abs(surface.implicit(points))) < 1e-9
    assert np.max(np.linalg.norm(points, axis=1)) <= surface.bounding_radius * (1 + 1e-12)


def test_sampling_is_reproducible(surface: Surface) -> None:
    a = surface.sample(np.random.default_rng(7), 50)
    b = surface.sample(np.random.default_rng(7), 50)
    np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("spread", [1e-3, 2e-2])
def test_projection_lands_on_surface(
    surface: Surface, rng: np.random.Generator, spread: float
) -> None:
    points = _near_surface(surface, rng, 300, spread)
    projected = surface.project(points)
    assert np.max(np.abs(surface.implicit(projected))) < 1e-9


def test_projection_of_surface_points_is_identity(
    surface: Surface, rng: np.random.Generator
) -> None:
    points = surface.sample(rng, 200)
    np.testing.assert_allclose(surface.project(points), points, atol=1e-10)


def test_projection_is_the_closest_point(surface: Surface, rng: np.random.Generator) -> None:
    """Against brute force over a dense sample, and the first-order optimality condition."""
    queries = _near_surface(surface, rng, 40, 3e-3)
    projected, normal = surface.project_with_normal(queries)
    offset = queries - projected
    tangential = offset - np.sum(offset * normal, axis=1, keepdims=True) * normal
    assert np.max(np.abs(tangential)) < 1e-9
    dense = surface.sample(np.random.default_rng(0), 100_000)
    brute = np.min(np.linalg.norm(dense[None] - queries[:, None], axis=2), axis=1)
    assert np.all(np.linalg.norm(offset, axis=1) <= brute + 1e-12)


def test_ellipsoid_projection_matches_brute_force_far_away(rng: np.random.Generator) -> None:
    """Eberly's projection is exact everywhere, inside and far outside."""
    e = Ellipsoid((0.05, 0.03, 0.02))
    queries = rng.uniform(-0.1, 0.1, size=(30, 3))
    queries[:5] *= 0.1  # deep inside
    dense = e.sample(np.random.default_rng(1), 200_000)
    brute = np.min(np.linalg.norm(dense[None] - queries[:, None], axis=2), axis=1)
    dist = np.linalg.norm(queries - e.project(queries), axis=1)
    assert np.all(dist <= brute + 1e-12)
    assert np.all(dist >= brute - 5e-4)  # the dense sample is ~0.2 mm apart


@pytest.mark.parametrize(
    "point, expected",
    [
        ((0.0, 0.0, 0.0), (0.0, 0.0, 0.02)),  # centre: end of the shortest axis
        ((0.0, 0.0, -0.01), (0.0, 0.0, -0.02)),
        ((0.2, 0.0, 0.0), (0.05, 0.0, 0.0)),
        # Inside on the long axis the closest point leaves it: x0 = a^2 p / (a^2 - c^2) (Eberly).
        ((0.01, 0.0, 0.0), (0.0119048, 0.0, 0.0194248)),
    ],
)
def test_ellipsoid_degenerate_projections(point: tuple, expected: tuple) -> None:
    e = Ellipsoid((0.05, 0.03, 0.02))
    x = e.project(np.array(point))
    assert abs(e.implicit(x)) < 1e-9
    np.testing.assert_allclose(np.abs(x), np.abs(expected), atol=1e-6)


def test_torus_projection_special_points() -> None:
    t = Torus(0.04, 0.01)
    np.testing.assert_allclose(t.project(np.array([0.0, 0.0, 0.0])), [0.03, 0.0, 0.0])
    np.testing.assert_allclose(t.project(np.array([0.0, 0.06, 0.0])), [0.0, 0.05, 0.0])
    np.testing.assert_allclose(t.project(np.array([0.0, 0.04, 0.0])), [0.0, 0.05, 0.0])
    np.testing.assert_allclose(t.project(np.array([0.04, 0.0, 0.5])), [0.04, 0.0, 0.01])


def test_projection_keeps_input_shape(surface: Surface) -> None:
    assert surface.project(np.array([0.1, 0.02, 0.03])).shape == (3,)
    assert surface.project(np.full((4, 2, 3), 0.05)).shape == (4, 2, 3)


def test_normals_are_unit_and_point_the_documented_way(
    surface: Surface, rng: np.random.Generator
) -> None:
    points = surface.sample(rng, 300)
    outward = surface.outward_normal(points)
    np.testing.assert_allclose(np.linalg.norm(outward, axis=1), 1.0, atol=1e-12)
    np.testing.assert_array_equal(surface.inward_normal(points), -outward)
    eps = 1e-5
    assert np.all(surface.implicit(points + eps * outward) > 0)  # outside
    assert np.all(surface.implicit(points - eps * outward) < 0)  # inside


def test_implicit_gradient_matches_finite_differences(
    surface: Surface, rng: np.random.Generator
) -> None:
    points = _near_surface(surface, rng, 50, 5e-3)
    h = 1e-7
    numeric = np.stack(
        [
            (surface.implicit(points + h * e) - surface.implicit(points - h * e)) / (2 * h)
            for e in np.eye(3)
        ],
        axis=1,
    )
    analytic = surface.implicit_gradient(points)
    np.testing.assert_allclose(analytic, numeric, rtol=1e-5, atol=1e-5 * np.abs(numeric).max())


def test_sphere_sampling_is_uniform_by_area(rng: np.random.Generator) -> None:
    """Archimedes: z is uniform on a sphere; on a torus the outer half holds more area."""
    z = Ellipsoid((1.0, 1.0, 1.0)).sample(rng, 20_000)[:, 2]
    counts, _ = np.histogram(z, bins=10, range=(-1, 1))
    expected = len(z) / 10
    assert np.max(np.abs(counts - expected)) < 5 * np.sqrt(expected)

    torus = Torus(2.0, 1.0)
    pts = torus.sample(rng, 20_000)
    outer = np.hypot(pts[:, 0], pts[:, 1]) > 2.0
    # Area of the outer half: (pi R + 2 r) / (2 pi R) of the whole = 0.659 for R=2, r=1.
    assert abs(outer.mean() - (np.pi * 2 + 2) / (2 * np.pi * 2)) < 0.015


def test_elongated_ellipsoid_sampling_follows_area(rng: np.random.Generator) -> None:
    """A prolate spheroid's area per unit length along its axis is largest at the middle."""
    pts = Ellipsoid((0.01, 0.01, 0.05)).sample(rng, 20_000)
    middle = np.mean(np.abs(pts[:, 2]) < 0.025)
    # Area of the band |z| < c/2 of a prolate spheroid a=1, c=5, by numerical integration.
    z = np.linspace(-5, 5, 200_001)
    rho = np.sqrt(1 - (z / 5) ** 2)
    ds = np.sqrt(1 + np.gradient(rho, z) ** 2)
    band = rho * ds
    expected = band[np.abs(z) < 2.5].sum() / band.sum()
    assert abs(middle - expected) < 0.015


@pytest.mark.parametrize("family", list(SURFACE_FAMILIES))
def test_random_surfaces_respect_their_ranges(family: str) -> None:
    rng = np.random.default_rng(3)
    cls = SURFACE_FAMILIES[family]
    for _ in range(50):
        s = random_surface(family, rng)
        assert isinstance(s, cls)
        assert s.bounding_radius <= cls.max_extent() + 1e-12
    a = random_surface(family, np.random.default_rng(5)).params()
    b = random_surface(family, np.random.default_rng(5)).params()
    assert a == b


def test_bad_parameters_raise_clear_errors() -> None:
    with pytest.raises(ValueError, match="positive"):
        Ellipsoid((0.1, -0.1, 0.1))
    with pytest.raises(ValueError, match="three"):
        Ellipsoid((0.1, 0.1))
    with pytest.raises(ValueError, match=r"e1 must lie in \(0, 2\)"):
        Superquadric((0.1, 0.1, 0.1), 2.5, 1.0)
    with pytest.raises(ValueError, match="minor_radius < major_radius"):
        Torus(0.01, 0.02)
    with pytest.raises(ValueError, match="valid: ellipsoid, superquadric, torus"):
        random_surface("cube", np.random.default_rng())
