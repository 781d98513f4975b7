"""The m-contact variants of CFGD (policies/reflex/fields.py): two-contact reduction, tangency,
and what each adds to eq. (8)."""

from __future__ import annotations

import numpy as np
import pytest

from policies.reflex.fields import (
    SPREAD_WEIGHT,
    barrier_cfgd_velocity,
    cfgd_velocity,
    m_contact_adjustment_velocity,
    null_space_spread_cfgd_velocity,
    spread_cfgd_velocity,
    tangent_projection,
)
from reflex_envs.geometry import Ellipsoid, spread_gradient, stability_gradient

VARIANTS = [spread_cfgd_velocity, null_space_spread_cfgd_velocity, barrier_cfgd_velocity]


def _contacts(seed: int, m: int) -> tuple[np.ndarray, np.ndarray]:
    surface = Ellipsoid((0.05, 0.035, 0.025))
    c = surface.sample(np.random.default_rng(seed), m)
    return c, surface.inward_normal(c)


@pytest.mark.parametrize("field", VARIANTS)
def test_two_contacts_are_the_papers_cfgd_exactly(field) -> None:
    for seed in range(5):
        c, n = _contacts(seed, 2)
        np.testing.assert_array_equal(field(c, n, 0.05), cfgd_velocity(c, n, 0.05))


@pytest.mark.parametrize("field", VARIANTS)
@pytest.mark.parametrize("m", [3, 4])
def test_variants_move_contacts_in_their_tangent_planes(field, m: int) -> None:
    c, n = _contacts(m, m)
    v = field(c, n, 0.05)
    assert v.shape == (m, 3) and np.isfinite(v).all()
    np.testing.assert_allclose(np.sum(v * n, axis=1), 0.0, atol=1e-12)
    assert not np.allclose(v, cfgd_velocity(c, n, 0.05))  # the spread term is active here


def test_spread_variant_adds_the_weighted_spread_descent() -> None:
    c, n = _contacts(1, 3)
    extra = spread_cfgd_velocity(c, n, 0.05) - cfgd_velocity(c, n, 0.05)
    expected = -0.05 * SPREAD_WEIGHT * tangent_projection(spread_gradient(c), n)
    np.testing.assert_allclose(extra, expected, rtol=1e-12, atol=1e-15)
    # The repulsion pushes the closest pair apart.
    i, j = 0, 1
    gap = c[i] - c[j]
    assert np.dot(expected[i] - expected[j], gap) > 0


@pytest.mark.parametrize("field", [null_space_spread_cfgd_velocity, barrier_cfgd_velocity])
def test_null_space_variants_leave_the_first_order_change_of_f_to_cfgd(field) -> None:
    for seed in range(5):
        c, n = _contacts(seed, 3)
        extra = field(c, n, 0.05) - cfgd_velocity(c, n, 0.05)
        g = tangent_projection(stability_gradient(c, n), n)
        assert abs(np.sum(extra * g)) < 1e-9 * np.linalg.norm(extra) * np.linalg.norm(g) + 1e-15


def test_barrier_variant_is_plain_cfgd_when_contacts_are_spread() -> None:
    a = 2 * np.pi * np.arange(3) / 3 + 0.3
    c = 0.04 * np.stack([np.cos(a), np.sin(a), 0.2 * np.ones(3)], axis=1)
    n = -c / np.linalg.norm(c, axis=1, keepdims=True)
    np.testing.assert_array_equal(barrier_cfgd_velocity(c, n, 0.05), cfgd_velocity(c, n, 0.05))
    squeezed = c.copy()
    squeezed[1] = c[0] + 0.2 * (c[1] - c[0])  # pair (0, 1) well below half the largest distance
    assert not np.allclose(
        barrier_cfgd_velocity(squeezed, n, 0.05), cfgd_velocity(squeezed, n, 0.05)
    )


def test_the_adopted_m_contact_field_is_cfgd_for_two_and_the_barrier_variant_beyond() -> None:
    for m in (2, 3, 4):
        c, n = _contacts(7, m)
        expected = cfgd_velocity(c, n, 0.05) if m == 2 else barrier_cfgd_velocity(c, n, 0.05)
        np.testing.assert_array_equal(m_contact_adjustment_velocity(c, n, 0.05), expected)
