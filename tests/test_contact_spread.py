"""Pair distances and the two spread terms for m contacts: values and analytic gradients."""

from __future__ import annotations

import numpy as np
import pytest

from reflex_envs.geometry import contact_spread as cs
from reflex_envs.geometry import grasp_stability


def _numeric_gradient(fn, points: np.ndarray, h: float = 1e-7) -> np.ndarray:
    grad = np.zeros_like(points)
    for idx in np.ndindex(points.shape):
        step = np.zeros_like(points)
        step[idx] = h
        grad[idx] = (fn(points + step) - fn(points - step)) / (2 * h)
    return grad


def _equilateral_great_circle(radius: float) -> np.ndarray:
    a = 2 * np.pi * np.arange(3) / 3
    return radius * np.stack([np.cos(a), np.sin(a), np.zeros(3)], axis=1)


def test_pair_distances_in_triu_order_and_the_smallest() -> None:
    c = np.array([[0.0, 0, 0], [0.03, 0, 0], [0, 0.04, 0]])
    np.testing.assert_allclose(cs.pair_distances(c), [0.03, 0.04, 0.05])
    assert cs.min_pair_distance(c) == pytest.approx(0.03)
    with pytest.raises(ValueError, match=r"shape \(m, 3\) with m >= 2"):
        cs.min_pair_distance(np.zeros((1, 3)))


@pytest.mark.parametrize("m", [2, 3, 4, 6])
def test_spread_gradient_matches_finite_differences(m: int) -> None:
    c = np.random.default_rng(m).normal(scale=0.03, size=(m, 3))
    np.testing.assert_allclose(
        cs.spread_gradient(c), _numeric_gradient(cs.spread_energy, c), rtol=1e-5, atol=1e-3
    )


@pytest.mark.parametrize("m", [3, 4, 5])
def test_barrier_gradient_matches_finite_differences(m: int) -> None:
    rng = np.random.default_rng(10 + m)
    c = rng.normal(scale=0.03, size=(m, 3))
    dist = np.sort(cs.pair_distances(c))
    d = float(dist[0] + dist[1]) / 2  # the closest pair inside, the others outside
    assert 0 < cs.separation_barrier(c, d)
    np.testing.assert_allclose(
        cs.separation_barrier_gradient(c, d),
        _numeric_gradient(lambda p: cs.separation_barrier(p, d), c),
        rtol=1e-5,
        atol=1e-3,
    )


def test_barrier_vanishes_once_every_pair_is_far_enough() -> None:
    c = _equilateral_great_circle(0.04)  # all pairs 0.0693 m apart
    assert cs.separation_barrier(c, 0.069) == 0.0
    np.testing.assert_array_equal(cs.separation_barrier_gradient(c, 0.069), 0.0)
    assert cs.separation_barrier(c, 0.07) > 0.0
    assert cs.spread_energy(np.array([[0.0, 0, 0], [0, 0, 0], [1, 0, 0]])) == np.inf


def test_on_a_sphere_the_spread_optimum_is_the_non_degenerate_equilibrium() -> None:
    """Three contacts at 120 degrees on a great circle: f = 0, and the spread energy is stationary
    along the sphere (its gradient is radial), so the two criteria agree there."""
    c = _equilateral_great_circle(0.04)
    normals = -c / 0.04
    assert grasp_stability(c, normals) == pytest.approx(0.0, abs=1e-12)
    g = cs.spread_gradient(c)
    tangential = g - np.sum(g * normals, axis=1, keepdims=True) * normals
    np.testing.assert_allclose(tangential, 0.0, atol=1e-10)
    # A doubled antipodal grasp (two contacts nearly merged) also has f ~ 0 but a huge spread cost.
    merged = np.array([[0.04, 0, 0], [0.04, 1e-4, 0], [-0.04, 0, 0]])
    assert cs.spread_energy(merged) > cs.spread_energy(c) + 5.0
